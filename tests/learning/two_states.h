// The smallest world the learner tests compute by hand: one sensor, Pink_Ball,
// whose two values are the two states, and two actions.
#ifndef AIBO_TESTS_LEARNING_TWO_STATES_H_
#define AIBO_TESTS_LEARNING_TWO_STATES_H_

#include "learning/actions.h"

namespace aibo::learning::testing {

inline constexpr ActionId kSit = ActionId::kSitDown;
inline constexpr ActionId kStand = ActionId::kStandUp;
inline constexpr double kNoBall[] = {0};
inline constexpr double kBall[] = {1};

}  // namespace aibo::learning::testing

#endif  // AIBO_TESTS_LEARNING_TWO_STATES_H_
