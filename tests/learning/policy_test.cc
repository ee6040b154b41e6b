#include "learning/policy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace aibo::learning {
namespace {

std::vector<double> Gibbs(double beta, const std::vector<float>& q) {
  long double sum = 0;
  for (float v : q) sum += std::exp(static_cast<long double>(beta) * v);
  std::vector<double> p;
  for (float v : q)
    p.push_back(static_cast<double>(std::exp(static_cast<long double>(beta) * v) / sum));
  return p;
}

TEST(PolicyTest, SoftmaxEqualsTheGibbsFormula) {
  for (double beta : {0.5, 2.0, 9.0}) {
    const std::vector<float> q = {0.1f, -0.4f, 0.8f, 0.0f, 0.35f};
    std::vector<float> p(q.size());
    Softmax(beta, q, p);
    const auto expected = Gibbs(beta, q);
    for (size_t i = 0; i < q.size(); ++i) {
      EXPECT_NEAR(p[i], expected[i], 1e-6 * std::max(1.0, expected[i]))
          << beta << " " << i;
    }
  }
}

TEST(PolicyTest, BetaZeroIsUniform) {
  const std::vector<float> q = {5, -3, 100, 0};
  std::vector<float> p(4);
  Softmax(0, q, p);
  for (float v : p) EXPECT_FLOAT_EQ(v, 0.25f);
}

TEST(PolicyTest, HugeBetaTimesQDoesNotOverflow) {
  const std::vector<float> q = {1000.0f, 999.9f, -1000.0f, 1000.0f};
  std::vector<float> p(4);
  Softmax(50.0, q, p);  // beta * Q = 50,000
  float sum = 0;
  for (float v : p) {
    EXPECT_TRUE(std::isfinite(v));
    sum += v;
  }
  EXPECT_NEAR(sum, 1.0f, 1e-6f);
  // Relative to the maximum: exp(0), exp(-50 * 0.1), exp(-100000), exp(0).
  const double gap = 50.0 * (1000.0 - static_cast<double>(q[1]));
  const double total = 2.0 + std::exp(-gap);
  EXPECT_NEAR(p[0], 1.0 / total, 1e-6);
  EXPECT_NEAR(p[3], 1.0 / total, 1e-6);
  EXPECT_NEAR(p[1], std::exp(-gap) / total, 1e-6);
  EXPECT_LT(p[2], 1e-30f);
}

TEST(PolicyTest, LargeBetaApproachesGreedy) {
  const std::vector<float> q = {0.2f, 0.9f, 0.3f};
  std::vector<float> p(3);
  Softmax(200.0, q, p);
  EXPECT_GT(p[1], 0.999999f);
}

TEST(PolicyTest, EpsilonGreedyAndGreedy) {
  const std::vector<float> q = {0.1f, 0.7f, 0.7f, 0.2f};
  std::vector<float> p(4);
  ActionProbabilities({PolicyKind::kEpsilonGreedy, 0, 0.2}, q, p);
  EXPECT_FLOAT_EQ(p[0], 0.05f);
  EXPECT_FLOAT_EQ(p[1], 0.05f + 0.4f);
  EXPECT_FLOAT_EQ(p[2], 0.05f + 0.4f);
  ActionProbabilities({PolicyKind::kGreedy, 0, 0}, q, p);
  EXPECT_FLOAT_EQ(p[0], 0.0f);
  EXPECT_FLOAT_EQ(p[1], 0.5f);
  EXPECT_EQ(ArgMax(q), 1);
  EXPECT_TRUE(IsGreedy(q, 2));
  EXPECT_FALSE(IsGreedy(q, 3));
}

TEST(PolicyTest, SamplingFollowsTheProbabilitiesAndIsReproducible) {
  const std::vector<float> p = {0.1f, 0.6f, 0.0f, 0.3f};
  Rng a(99), b(99);
  std::vector<int> counts(4, 0);
  for (int i = 0; i < 100000; ++i) {
    const int x = SampleIndex(p, &a);
    ASSERT_EQ(x, SampleIndex(p, &b));
    ++counts[x];
  }
  EXPECT_EQ(counts[2], 0);
  EXPECT_NEAR(counts[0] / 1e5, 0.1, 0.01);
  EXPECT_NEAR(counts[1] / 1e5, 0.6, 0.01);
  EXPECT_NEAR(counts[3] / 1e5, 0.3, 0.01);
}

}  // namespace
}  // namespace aibo::learning
