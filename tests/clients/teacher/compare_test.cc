// Two small runs compared round by round, against figures worked by hand
// (seed_difference_test.cc works the intervals).
#include "clients/teacher/compare.h"

#include <gtest/gtest.h>

namespace aibo::teacher {
namespace {

RoundRow Row(uint64_t seed, int round, int successes, int evaluations = 4) {
  RoundRow r;
  r.seed = seed;
  r.round = round;
  r.successes = successes;
  r.evaluations = evaluations;
  return r;
}

// A: round 1 seeds 1..3 with 1, 2, 3 of 4; round 2 all 4 of 4.
// B: round 1 with 2, 4, 3 of 4; round 2 all 4 of 4; a round 3 A lacks.
std::vector<RoundRow> RunA() {
  return {Row(1, 1, 1), Row(2, 1, 2), Row(3, 1, 3),
          Row(1, 2, 4), Row(2, 2, 4), Row(3, 2, 4)};
}
std::vector<RoundRow> RunB() {
  return {Row(1, 1, 2), Row(2, 1, 4), Row(3, 1, 3), Row(1, 2, 4), Row(2, 2, 4),
          Row(3, 2, 4), Row(1, 3, 1), Row(2, 3, 1), Row(3, 3, 1)};
}

TEST(CompareTest, RoundsSideBySideWithTheDifferenceOverSeeds) {
  const Comparison c = Compare(RunA(), RunB());
  EXPECT_EQ(c.a.seeds, 3);
  EXPECT_EQ(c.a.rounds, 2);
  EXPECT_EQ(c.a.k_min, 4);
  EXPECT_EQ(c.a.k_max, 4);
  EXPECT_EQ(c.b.rounds, 3);
  ASSERT_EQ(c.rounds.size(), 2u);
  EXPECT_TRUE(c.only_a.empty());
  EXPECT_EQ(c.only_b, std::vector<int>{3});

  const RoundComparison& r1 = c.rounds[0];
  EXPECT_EQ(r1.round, 1);
  EXPECT_DOUBLE_EQ(r1.a.rate, 6.0 / 12);
  EXPECT_DOUBLE_EQ(r1.b.rate, 9.0 / 12);
  EXPECT_NEAR(r1.welch.difference, 0.25, 1e-12);
  EXPECT_NEAR(r1.welch.ci.low, -0.316741, 1e-5);
  EXPECT_NEAR(r1.welch.ci.high, 0.816741, 1e-5);
  ASSERT_TRUE(r1.paired.has_value());
  EXPECT_NEAR(r1.paired->ci.low, -0.371034, 1e-5);
  EXPECT_NEAR(r1.paired->ci.high, 0.871034, 1e-5);

  const RoundComparison& r2 = c.rounds[1];
  EXPECT_DOUBLE_EQ(r2.welch.difference, 0.0);
  EXPECT_DOUBLE_EQ(r2.welch.ci.low, 0.0);
  EXPECT_DOUBLE_EQ(r2.welch.ci.high, 0.0);
}

// Two rounds compared: each all-rounds interval is at 1 - 0.05 / 2 = 97.5%.
// Round 1's paired differences 0.25, 0.5, 0 have mean 0.25 and standard error
// 0.25 / sqrt(3); with 2 degrees of freedom t(p) = (2p - 1) / sqrt(2p(1 - p)),
// so t(0.9875) = 0.975 / sqrt(0.0246875) = 6.205350 and the half-width is
// 0.895672 (the 95% one, t(0.975) = 4.302653, is 0.621034).
TEST(CompareTest, TheAllRoundsIntervalHoldsForEveryRoundAtOnce) {
  const Comparison c = Compare(RunA(), RunB());
  EXPECT_DOUBLE_EQ(c.all_rounds_level, 0.975);
  ASSERT_EQ(c.rounds.size(), 2u);
  EXPECT_NEAR(c.rounds[0].all_rounds.difference, 0.25, 1e-12);
  EXPECT_NEAR(c.rounds[0].all_rounds.ci.low, 0.25 - 0.895672, 1e-5);
  EXPECT_NEAR(c.rounds[0].all_rounds.ci.high, 0.25 + 0.895672, 1e-5);
  EXPECT_DOUBLE_EQ(c.rounds[1].all_rounds.ci.low, 0.0);
  EXPECT_DOUBLE_EQ(c.rounds[1].all_rounds.ci.high, 0.0);

  const std::string t = ComparisonTable(c, "a.csv", "b.csv");
  EXPECT_NE(t.find("all 2 rounds at once (each at 97.5%)"), std::string::npos) << t;
  EXPECT_NE(t.find("[-37.1%, +87.1%]  [-64.6%, +114.6%]"), std::string::npos) << t;

  // Other seeds: the all-rounds interval is Welch's, widened the same way.
  std::vector<RoundRow> other = RunB();
  for (RoundRow& r : other) r.seed += 10;
  const Comparison w = Compare(RunA(), other);
  ASSERT_FALSE(w.rounds.empty());
  EXPECT_FALSE(w.rounds[0].paired.has_value());
  EXPECT_LT(w.rounds[0].all_rounds.ci.low, w.rounds[0].welch.ci.low);
  EXPECT_GT(w.rounds[0].all_rounds.ci.high, w.rounds[0].welch.ci.high);

  // One round: nothing to hold together, no column.
  const std::string one =
      ComparisonTable(Compare({Row(1, 1, 2), Row(2, 1, 3)}, {Row(1, 1, 3), Row(2, 1, 4)}),
                      "a", "b");
  EXPECT_EQ(one.find("all rounds"), std::string::npos) << one;
}

TEST(CompareTest, TheTableSaysWhatItPrints) {
  const std::string t = ComparisonTable(Compare(RunA(), RunB()), "a.csv", "b.csv");
  EXPECT_NE(t.find("A: a.csv (3 seeds, K = 4, 2 rounds)"), std::string::npos) << t;
  EXPECT_NE(t.find("B: b.csv (3 seeds, K = 4, 3 rounds)"), std::string::npos) << t;
  EXPECT_NE(t.find("Welch"), std::string::npos) << t;
  EXPECT_NE(t.find("paired"), std::string::npos) << t;
  EXPECT_NE(
      t.find("    1    50.0%    75.0%   +25.0%   [-31.7%, +81.7%]   [-37.1%, +87.1%]"),
      std::string::npos)
      << t;
  EXPECT_NE(
      t.find("    2   100.0%   100.0%    +0.0%     [+0.0%, +0.0%]     [+0.0%, +0.0%]"),
      std::string::npos)
      << t;
  EXPECT_NE(t.find("Rounds only B has, left out: 3."), std::string::npos) << t;
}

// Different seeds: no paired interval; one seed: no interval at all.
TEST(CompareTest, OtherSeedsAreNotPairedAndOneSeedHasNoInterval) {
  std::vector<RoundRow> other = RunB();
  for (RoundRow& r : other) r.seed += 10;
  const Comparison c = Compare(RunA(), other);
  ASSERT_FALSE(c.rounds.empty());
  EXPECT_FALSE(c.rounds[0].paired.has_value());
  const std::string t = ComparisonTable(c, "a", "b");
  EXPECT_NE(t.find("no paired interval"), std::string::npos) << t;
  EXPECT_EQ(t.find("95% paired"), std::string::npos) << t;

  const std::string one =
      ComparisonTable(Compare({Row(1, 1, 2)}, {Row(1, 1, 3)}), "a", "b");
  EXPECT_NE(one.find("n/a (one seed)"), std::string::npos) << one;
}

TEST(CompareTest, ResultsAreAPathOrANameInTheResultsDirectory) {
  EXPECT_EQ(ResultsPath("x/y.csv", "out"), "x/y.csv");
  EXPECT_EQ(ResultsPath("y.csv", "out"), "y.csv");
  EXPECT_EQ(ResultsPath("andys_test-max", "out"), "out/andys_test-max.csv");
}

}  // namespace
}  // namespace aibo::teacher
