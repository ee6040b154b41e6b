// The difference of two runs' mean per-seed success fractions and its 95%
// intervals, against figures worked by hand (t quantiles from a table).
#include "clients/teacher/seed_difference.h"

#include <gtest/gtest.h>

#include <cmath>

namespace aibo::teacher {
namespace {

TEST(SeedDifferenceTest, StudentTQuantilesMatchTheTable) {
  EXPECT_NEAR(StudentTQuantile(0.975, 1), 12.706205, 1e-5);
  EXPECT_NEAR(StudentTQuantile(0.975, 2), 4.302653, 1e-5);
  EXPECT_NEAR(StudentTQuantile(0.975, 4), 2.776445, 1e-5);
  EXPECT_NEAR(StudentTQuantile(0.975, 10), 2.228139, 1e-5);
  EXPECT_NEAR(StudentTQuantile(0.975, 1e6), 1.959966, 1e-5);
  // The 99% two-sided quantiles (a Bonferroni level for five rounds).
  EXPECT_NEAR(StudentTQuantile(0.995, 4), 4.604095, 1e-5);
  EXPECT_NEAR(StudentTQuantile(0.995, 9), 3.249836, 1e-5);
  EXPECT_NEAR(StudentTQuantile(0.025, 4), -2.776445, 1e-5);
  EXPECT_NEAR(StudentTQuantile(0.5, 3), 0.0, 1e-9);
}

// A: 1, 2, 3 of 4 (0.25, 0.5, 0.75); B: 2, 4, 3 of 4 (0.5, 1, 0.75). Both
// have mean-square spread 0.0625, so se = sqrt(2 * 0.0625 / 3) = 0.204124 and
// Welch's df = 4: 0.25 -/+ 2.776445 * 0.204124.
TEST(SeedDifferenceTest, WelchOverThreeSeedsEach) {
  const SeedDifference d = WelchDifference({0.25, 0.5, 0.75}, {0.5, 1.0, 0.75});
  EXPECT_TRUE(d.has_interval);
  EXPECT_NEAR(d.difference, 0.25, 1e-12);
  EXPECT_NEAR(d.standard_error, 0.204124, 1e-6);
  EXPECT_NEAR(d.degrees_of_freedom, 4.0, 1e-9);
  EXPECT_NEAR(d.ci.low, -0.316741, 1e-5);
  EXPECT_NEAR(d.ci.high, 0.816741, 1e-5);
}

// Unequal sizes and spreads: A = 0, 0.5, 1 (var 0.25, n 3), B = 0, 1 (var 0.5,
// n 2): df = (1/12 + 1/4)^2 / ((1/12)^2 / 2 + (1/4)^2 / 1) = 1.684211.
TEST(SeedDifferenceTest, WelchDegreesOfFreedomAreFractional) {
  const SeedDifference d = WelchDifference({0, 0.5, 1}, {0, 1});
  EXPECT_NEAR(d.difference, 0.0, 1e-12);
  EXPECT_NEAR(d.standard_error, std::sqrt(1.0 / 3), 1e-9);
  EXPECT_NEAR(d.degrees_of_freedom, 1.684211, 1e-6);
  EXPECT_GT(d.ci.high, StudentTQuantile(0.975, 2) * d.standard_error);
}

// The per-seed differences 0.25, 0.5, 0: mean 0.25, variance 0.0625, se
// 0.144338, df 2: 0.25 -/+ 4.302653 * 0.144338.
TEST(SeedDifferenceTest, PairedOverTheSameSeeds) {
  const SeedDifference d = PairedDifference({0.25, 0.5, 0.75}, {0.5, 1.0, 0.75});
  EXPECT_TRUE(d.has_interval);
  EXPECT_NEAR(d.difference, 0.25, 1e-12);
  EXPECT_NEAR(d.standard_error, 0.144338, 1e-6);
  EXPECT_DOUBLE_EQ(d.degrees_of_freedom, 2.0);
  EXPECT_NEAR(d.ci.low, -0.371034, 1e-5);
  EXPECT_NEAR(d.ci.high, 0.871034, 1e-5);
}

TEST(SeedDifferenceTest, NoSpreadGivesThePointAndOneSeedNoInterval) {
  const SeedDifference same = WelchDifference({1, 1, 1}, {0.5, 0.5});
  EXPECT_TRUE(same.has_interval);
  EXPECT_DOUBLE_EQ(same.difference, -0.5);
  EXPECT_DOUBLE_EQ(same.ci.low, -0.5);
  EXPECT_DOUBLE_EQ(same.ci.high, -0.5);
  const SeedDifference one = WelchDifference({0.2}, {0.4, 0.6});
  EXPECT_FALSE(one.has_interval);
  EXPECT_NEAR(one.difference, 0.3, 1e-12);
  EXPECT_FALSE(PairedDifference({0.2}, {0.4}).has_interval);
  EXPECT_FALSE(WelchDifference({}, {0.4, 0.6}).has_interval);
}

}  // namespace
}  // namespace aibo::teacher
