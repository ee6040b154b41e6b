#include "learning/policy.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace aibo::learning {
namespace {

// exp(x) for x <= 0, accurate to a few ulp in float, written so that the
// compiler vectorizes the loop (std::exp calls do not).
inline float ExpNonPositive(float x) {
  x = x < -87.0f ? -87.0f : x;
  const float kLog2e = 1.44269504088896341f;
  const float kLn2Hi = 0.693359375f;
  const float kLn2Lo = -2.12194440e-4f;
  // Round to nearest by the 1.5 * 2^23 trick; valid because |x * log2e| < 2^22.
  const float kRound = 12582912.0f;
  const float n = (x * kLog2e + kRound) - kRound;
  float r = x - n * kLn2Hi;
  r = r - n * kLn2Lo;
  // Polynomial for exp(r) on [-ln2/2, ln2/2] (Cephes expf coefficients).
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const int32_t bits = (static_cast<int32_t>(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

}  // namespace

std::string_view PolicyKindName(PolicyKind kind) {
  switch (kind) {
    case PolicyKind::kSoftmax:
      return "softmax";
    case PolicyKind::kEpsilonGreedy:
      return "epsilon_greedy";
    case PolicyKind::kGreedy:
      return "greedy";
  }
  return "softmax";
}

StatusOr<PolicyKind> PolicyKindFromName(std::string_view name) {
  if (name == "softmax") return PolicyKind::kSoftmax;
  if (name == "epsilon_greedy") return PolicyKind::kEpsilonGreedy;
  if (name == "greedy") return PolicyKind::kGreedy;
  return InvalidArgumentError("unknown policy '" + std::string(name) +
                              "' (expected softmax, epsilon_greedy or greedy)");
}

namespace {

// Maximum and sum over a row with eight independent accumulators: a single
// running value makes every step wait for the previous one.
float RowMax(const float* q, size_t n) {
  float m[8];
  for (float& x : m) x = -std::numeric_limits<float>::infinity();
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    for (int j = 0; j < 8; ++j) m[j] = m[j] > q[i + j] ? m[j] : q[i + j];
  }
  for (; i < n; ++i) m[0] = m[0] > q[i] ? m[0] : q[i];
  for (int j = 1; j < 8; ++j) m[0] = m[0] > m[j] ? m[0] : m[j];
  return m[0];
}

float RowSum(const float* p, size_t n) {
  float s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    for (int j = 0; j < 8; ++j) s[j] += p[i + j];
  }
  for (; i < n; ++i) s[0] += p[i];
  return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
}

}  // namespace

void Softmax(double beta, std::span<const float> q, std::span<float> probs) {
  const size_t n = q.size();
  const float max = RowMax(q.data(), n);
  const float b = static_cast<float>(beta);
  // beta * (Q_i - max) <= 0, so every term is in (0, 1] and the max term is 1.
  // Kept free of the reduction so that it vectorizes.
  for (size_t i = 0; i < n; ++i) probs[i] = ExpNonPositive(b * (q[i] - max));
  const float inv = 1.0f / RowSum(probs.data(), n);
  for (size_t i = 0; i < n; ++i) probs[i] *= inv;
}

int ArgMax(std::span<const float> q) {
  int best = 0;
  for (size_t i = 1; i < q.size(); ++i) {
    if (q[i] > q[best]) best = static_cast<int>(i);
  }
  return best;
}

bool IsGreedy(std::span<const float> q, int index) {
  return q[index] >= RowMax(q.data(), q.size());
}

void ActionProbabilities(const PolicyParams& params, std::span<const float> q,
                         std::span<float> probs) {
  const size_t n = q.size();
  if (params.kind == PolicyKind::kSoftmax) {
    Softmax(params.beta, q, probs);
    return;
  }
  // Greedy mass spread evenly over the maxima, so ties are broken fairly.
  const float max = q[ArgMax(q)];
  int ties = 0;
  for (size_t i = 0; i < n; ++i) ties += q[i] == max;
  const double eps = params.kind == PolicyKind::kEpsilonGreedy ? params.epsilon : 0.0;
  const float base = static_cast<float>(eps / n);
  const float greedy = static_cast<float>((1.0 - eps) / ties);
  for (size_t i = 0; i < n; ++i) probs[i] = base + (q[i] == max ? greedy : 0.0f);
}

int SampleIndex(std::span<const float> probs, Rng* rng) {
  const float u = static_cast<float>(rng->Uniform());
  float acc = 0.0f;
  int last_positive = 0;
  for (size_t i = 0; i < probs.size(); ++i) {
    if (probs[i] <= 0.0f) continue;
    acc += probs[i];
    last_positive = static_cast<int>(i);
    if (u < acc) return last_positive;
  }
  return last_positive;  // rounding left u above the total
}

}  // namespace aibo::learning
