// How a policy's choice of an action relates to what it preferred, from the
// probabilities aibod reports with each step; the teacher marks each action of
// an episode's transcript with it. Pure functions.
#ifndef AIBO_CLIENTS_TEACHER_POLICY_CHOICE_H_
#define AIBO_CLIENTS_TEACHER_POLICY_CHOICE_H_

#include <span>

namespace aibo::teacher {

// For the choice of the action at `chosen` (an index into `probabilities`, one
// per enabled action): kNoPreference when every action was equally likely (its
// values were all equal, typically in a state never visited), kExploring when
// another action was more likely, kBest when none was; kUnknown without
// probabilities (a person's command) or with an index out of range.
enum class PolicyChoice { kUnknown, kNoPreference, kExploring, kBest };
PolicyChoice ClassifyChoice(std::span<const float> probabilities, int chosen);

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_POLICY_CHOICE_H_
