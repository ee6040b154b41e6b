// The thesis's catalogue of 24 actions (Table 3) and the subset a learner uses.
//
// Ids are stable: they are stored in the experience log and sent over the wire,
// so they never change meaning. An ActionSet maps enabled ids to the dense column
// indices of a Q-table row. Immutable after construction; safe to share.
#ifndef AIBO_LEARNING_ACTIONS_H_
#define AIBO_LEARNING_ACTIONS_H_

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace aibo::learning {

enum class ActionId : uint8_t {
  kDoNothing = 0,
  kSitDown,
  kStandUp,
  kLieDown,
  kWalkForward,
  kWalkBackward,
  kLookDown,
  kLookUp,
  kTurnRight,
  kTurnLeft,
  kLookRight,
  kLookLeft,
  kLookUpLeft,
  kLookUpRight,
  kLookDownLeft,
  kLookDownRight,
  kWalkForwardLeft,
  kWalkForwardRight,
  kWalkBackwardLeft,
  kWalkBackwardRight,
  kSearchPinkBall,
  kSingHappySong,
  kSingSadSong,
  kLookAhead,
};

inline constexpr int kNumActions = 24;

struct ActionInfo {
  ActionId id;
  std::string_view name;   // snake_case, e.g. "sit_down"; stable
  std::string_view label;  // the thesis's words, e.g. "Sit down"
};

// All 24 actions in id order.
const std::array<ActionInfo, kNumActions>& ActionCatalogue();

std::string_view ActionName(ActionId id);
// The name of a wire id, for messages: "sit_down" for 1, "action_<id>" for an
// id that is not one of the 24.
std::string ActionNameForId(int id);
// Accepts the snake_case name. NOT_FOUND-style error names the unknown action.
StatusOr<ActionId> ActionFromName(std::string_view name);
// INVALID_ARGUMENT when id is not one of the 24.
StatusOr<ActionId> ActionFromInt(int id);

// The enabled actions, in the order of the Q-table's columns.
class ActionSet {
 public:
  // All 24 actions.
  ActionSet();
  // REQUIRES nothing; returns INVALID_ARGUMENT on an empty or duplicated list.
  static StatusOr<ActionSet> Create(std::vector<ActionId> actions);
  static StatusOr<ActionSet> FromNames(std::span<const std::string> names);

  int size() const { return static_cast<int>(actions_.size()); }
  ActionId at(int index) const { return actions_[index]; }
  const std::vector<ActionId>& actions() const { return actions_; }
  // Column index of id, or -1 when it is not enabled or not one of the 24 (an
  // id cast from a stored or received integer may be anything).
  int IndexOf(ActionId id) const {
    const int i = static_cast<int>(id);
    return i >= 0 && i < kNumActions ? index_[i] : -1;
  }
  bool Contains(ActionId id) const { return IndexOf(id) >= 0; }

  friend bool operator==(const ActionSet& a, const ActionSet& b) {
    return a.actions_ == b.actions_;
  }

 private:
  std::vector<ActionId> actions_;
  std::array<int8_t, kNumActions> index_{};
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_ACTIONS_H_
