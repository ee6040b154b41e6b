// The smallest world the learner tests compute by hand: one sensor, Pink_Ball,
// whose two values are the two states, and two actions.
#ifndef AIBO_TESTS_LEARNING_TWO_STATES_H_
#define AIBO_TESTS_LEARNING_TWO_STATES_H_

#include "learning/actions.h"
#include "learning/learner_config.h"

namespace aibo::learning::testing {

inline constexpr ActionId kSit = ActionId::kSitDown;
inline constexpr ActionId kStand = ActionId::kStandUp;
inline constexpr double kNoBall[] = {0};
inline constexpr double kBall[] = {1};

// A learner over the two states, easy to follow by hand: no memory, alpha 0.5,
// gamma 0.9, no traces beyond one step (lambda 0), no instant replays, r_rc
// 0.2, final feedback keyed on the transition and decided by its counts.
inline LearnerConfig HandComputed(ActionSet actions) {
  LearnerConfig c;
  c.sensors = {{"Pink_Ball", *Discretizer::Integer(0, 1), {}}};
  c.actions = std::move(actions);
  c.memory_length = 0;
  c.td.alpha = 0.5;
  c.td.gamma = 0.9;
  c.td.lambda = 0.0;
  c.td.instant_replays = 0;
  c.reward.remote_control_reward = 0.2;
  c.reward.final_key = FinalKey::kTransition;
  c.reward.resolve_by_evidence = true;
  return c;
}

}  // namespace aibo::learning::testing

#endif  // AIBO_TESTS_LEARNING_TWO_STATES_H_
