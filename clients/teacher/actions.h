// The thesis's 24 actions (Table 3) by their stable ids and snake_case names,
// as aibo.v1 numbers them (proto/aibo/v1/common.proto). The teacher speaks
// names in scenario files and ids on the wire.
#ifndef AIBO_CLIENTS_TEACHER_ACTIONS_H_
#define AIBO_CLIENTS_TEACHER_ACTIONS_H_

#include <span>
#include <string>
#include <string_view>

#include "common/status.h"

namespace aibo::teacher {

inline constexpr int kNumActions = 24;

// "sit_down" for 1; "action_<id>" for an id out of range.
std::string ActionName(int id);
// The id of a snake_case name; INVALID_ARGUMENT naming it when unknown.
StatusOr<int> ActionByName(std::string_view name);
// How a policy's choice of the action at `chosen` (an index into
// `probabilities`, one per enabled action) relates to what it preferred:
// kNoPreference when every action was equally likely (its values were all
// equal, typically in a state never visited), kExploring when another action
// was more likely, kBest when none was; kUnknown without probabilities (a
// person's command) or with an index out of range.
enum class PolicyChoice { kUnknown, kNoPreference, kExploring, kBest };
PolicyChoice ClassifyChoice(std::span<const float> probabilities, int chosen);

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_ACTIONS_H_
