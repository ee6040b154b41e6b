// Action-selection policies over one row of Q-values (thesis section 3.7).
//
// Softmax/Gibbs: P(a_i) = exp(beta Q_i) / sum_j exp(beta Q_j), computed with the
// maximum subtracted (log-sum-exp), so beta*Q in the thousands cannot overflow;
// beta = 0 is uniform, large beta approaches greedy. Epsilon-greedy and greedy
// (ties broken uniformly). Randomness only from the Rng passed in.
// Stateless functions; thread-safe.
#ifndef AIBO_LEARNING_POLICY_H_
#define AIBO_LEARNING_POLICY_H_

#include <cstdint>
#include <span>
#include <string_view>

#include "common/status.h"
#include "learning/rng.h"

namespace aibo::learning {

enum class PolicyKind : uint8_t { kSoftmax = 0, kEpsilonGreedy = 1, kGreedy = 2 };

std::string_view PolicyKindName(PolicyKind kind);
StatusOr<PolicyKind> PolicyKindFromName(std::string_view name);

struct PolicyParams {
  PolicyKind kind = PolicyKind::kSoftmax;
  double beta = 50.0;    // softmax sharpness; the thesis used 9 and later 50
  double epsilon = 0.1;  // epsilon-greedy exploration rate
};

// Fills probs (same size as q) with the policy's action probabilities.
void ActionProbabilities(const PolicyParams& params, std::span<const float> q,
                         std::span<float> probs);
// Softmax probabilities. REQUIRES: beta >= 0, probs.size() == q.size() <= 64.
void Softmax(double beta, std::span<const float> q, std::span<float> probs);
// Samples an index from probabilities that sum to 1 (one uniform draw).
int SampleIndex(std::span<const float> probs, Rng* rng);
// Index of the largest value; the first of equal maxima.
int ArgMax(std::span<const float> q);
// True when q[index] equals the row's maximum (ties count as greedy).
bool IsGreedy(std::span<const float> q, int index);

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_POLICY_H_
