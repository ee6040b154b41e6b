#include "learning/discretizer.h"

#include <gtest/gtest.h>

#include <vector>

namespace aibo::learning {
namespace {

int BinOf(const Discretizer& d, double v) {
  bool clamped = false;
  return d.Bin(v, &clamped);
}

bool Clamps(const Discretizer& d, double v) {
  bool clamped = false;
  d.Bin(v, &clamped);
  return clamped;
}

// The bin each value falls in, for a discretizer that must have been made.
void ExpectBins(const StatusOr<Discretizer>& d,
                const std::vector<std::pair<double, int>>& bins) {
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  for (auto [v, bin] : bins) EXPECT_EQ(BinOf(*d, v), bin) << v;
}

// Thesis Table 2: Distance 100-365 / 366-633 / 634-900.
TEST(DiscretizerTest, ThesisTableTwoThreeDistanceRegions) {
  auto d = Discretizer::Edges(100, 900, {366, 634});
  ASSERT_TRUE(d.ok());
  ExpectBins(d, {{100, 0}, {365, 0}, {366, 1}, {633, 1}, {634, 2}, {900, 2}});
  EXPECT_EQ(d->radix(), 3);
}

// Section 5.4.2: Distance 100-299 / 300-499 / 500-699 / 700-900.
TEST(DiscretizerTest, AndysTestFourSlotDistance) {
  ExpectBins(
      Discretizer::Edges(100, 900, {300, 500, 700}),
      {{100, 0}, {299, 0}, {300, 1}, {499, 1}, {500, 2}, {699, 2}, {700, 3}, {900, 3}});
}

// Section 5.4.2: ball distance 33-299 / 300-564 / 565-829 / 830-1094.
TEST(DiscretizerTest, AndysTestFourSlotBallDistance) {
  ExpectBins(
      Discretizer::Edges(33, 1094, {300, 565, 830}),
      {{33, 0}, {299, 0}, {300, 1}, {564, 1}, {565, 2}, {829, 2}, {830, 3}, {1094, 3}});
}

TEST(DiscretizerTest, OutOfRangeClampsAndSaysSo) {
  auto d = Discretizer::Edges(100, 900, {300, 500, 700});
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(BinOf(*d, 20), 0);
  EXPECT_TRUE(Clamps(*d, 20));
  EXPECT_EQ(BinOf(*d, 5000), 3);
  EXPECT_TRUE(Clamps(*d, 5000));
  EXPECT_FALSE(Clamps(*d, 100));
  EXPECT_FALSE(Clamps(*d, 900));
}

TEST(DiscretizerTest, EqualWidthBoundaries) {
  auto d = Discretizer::EqualWidth(0, 10, 5);
  ASSERT_TRUE(d.ok());
  ExpectBins(d, {{0, 0}, {1.999, 0}, {2, 1}, {9.999, 4}, {10, 4}});
  EXPECT_DOUBLE_EQ(d->BinCentre(0), 1.0);
  // Three equal bins over the thesis's Pink_Ball_H range.
  ExpectBins(Discretizer::EqualWidth(-20, 21, 3), {{-20, 0}, {0, 1}, {21, 2}});
}

TEST(DiscretizerTest, LogarithmicIsFinerCloseUp) {
  // Edges at 100 - 1 + 801^(i/4): about 104.3, 127.3 and 249.6 mm.
  ExpectBins(
      Discretizer::Logarithmic(100, 900, 4),
      {{100, 0}, {104, 0}, {105, 1}, {127, 1}, {128, 2}, {249, 2}, {250, 3}, {900, 3}});
}

TEST(DiscretizerTest, QuantileEdgesFollowTheData) {
  std::vector<double> samples;
  for (int i = 1; i <= 100; ++i) samples.push_back(i);
  auto d = Discretizer::Quantile(samples, 1, 100, 4);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->kind(), Discretizer::Kind::kQuantile);
  ASSERT_EQ(d->edges(), (std::vector<double>{26, 51, 76}));
  EXPECT_EQ(BinOf(*d, 25), 0);
  EXPECT_EQ(BinOf(*d, 26), 1);
  EXPECT_EQ(BinOf(*d, 76), 3);
  // Dense data in a narrow region gets the narrow bins.
  std::vector<double> skewed(90, 150.0);
  for (int i = 0; i < 10; ++i) skewed.push_back(800 + i);
  auto s = Discretizer::Quantile(skewed, 100, 900, 4);
  ASSERT_TRUE(s.ok());
  EXPECT_LE(s->radix(), 3);  // repeated quantiles merge
  EXPECT_FALSE(Discretizer::Quantile({}, 0, 1, 2).ok());
}

TEST(DiscretizerTest, VoiceIdMapsGoAheadToOne) {
  auto d = Discretizer::ValueMap({{37, 1}}, 0, 2);
  ASSERT_TRUE(d.ok());
  ExpectBins(d, {{37, 1}, {36, 0}, {0, 0}, {69, 0}});
  EXPECT_EQ(d->radix(), 2);
  EXPECT_FALSE(d->continuous());
  EXPECT_FALSE(Discretizer::ValueMap({{37, 2}}, 0, 2).ok());
  EXPECT_FALSE(Discretizer::ValueMap({{37, 1}, {37, 0}}, 0, 2).ok());
}

TEST(DiscretizerTest, IntegerIdentity) {
  auto d = Discretizer::Integer(0, 1);
  ASSERT_TRUE(d.ok());
  ExpectBins(d, {{0, 0}, {1, 1}});
  EXPECT_EQ(d->radix(), 2);
  EXPECT_TRUE(Clamps(*d, 7));
  EXPECT_FALSE(d->continuous());
}

TEST(DiscretizerTest, BadParametersAreRefusedWithAReason) {
  auto empty = Discretizer::EqualWidth(5, 5, 3);
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.status().message().find("min < max"), std::string::npos);
  EXPECT_FALSE(Discretizer::EqualWidth(0, 1, 0).ok());
  EXPECT_FALSE(Discretizer::Edges(100, 900, {500, 300}).ok());
  EXPECT_FALSE(Discretizer::Edges(100, 900, {100}).ok());
  EXPECT_FALSE(Discretizer::Integer(3, 1).ok());
}

}  // namespace
}  // namespace aibo::learning
