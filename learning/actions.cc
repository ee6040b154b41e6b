#include "learning/actions.h"

namespace aibo::learning {

const std::array<ActionInfo, kNumActions>& ActionCatalogue() {
  static const std::array<ActionInfo, kNumActions> kCatalogue = {{
      {ActionId::kDoNothing, "do_nothing", "Do nothing"},
      {ActionId::kSitDown, "sit_down", "Sit down"},
      {ActionId::kStandUp, "stand_up", "Stand up"},
      {ActionId::kLieDown, "lie_down", "Lie down"},
      {ActionId::kWalkForward, "walk_forward", "Walk forward"},
      {ActionId::kWalkBackward, "walk_backward", "Walk backward"},
      {ActionId::kLookDown, "look_down", "Look down"},
      {ActionId::kLookUp, "look_up", "Look up"},
      {ActionId::kTurnRight, "turn_right", "Turn right"},
      {ActionId::kTurnLeft, "turn_left", "Turn left"},
      {ActionId::kLookRight, "look_right", "Look right"},
      {ActionId::kLookLeft, "look_left", "Look left"},
      {ActionId::kLookUpLeft, "look_up_left", "Look up left"},
      {ActionId::kLookUpRight, "look_up_right", "Look up right"},
      {ActionId::kLookDownLeft, "look_down_left", "Look down left"},
      {ActionId::kLookDownRight, "look_down_right", "Look down right"},
      {ActionId::kWalkForwardLeft, "walk_forward_left", "Walk forward left"},
      {ActionId::kWalkForwardRight, "walk_forward_right", "Walk forward right"},
      {ActionId::kWalkBackwardLeft, "walk_backward_left", "Walk backward left"},
      {ActionId::kWalkBackwardRight, "walk_backward_right", "Walk backward right"},
      {ActionId::kSearchPinkBall, "search_pink_ball", "Search for pink ball"},
      {ActionId::kSingHappySong, "sing_happy_song", "Sing a happy song"},
      {ActionId::kSingSadSong, "sing_sad_song", "Sing a sad song"},
      {ActionId::kLookAhead, "look_ahead", "Look ahead"},
  }};
  return kCatalogue;
}

std::string_view ActionName(ActionId id) {
  const int i = static_cast<int>(id);
  if (i < 0 || i >= kNumActions) return "unknown_action";
  return ActionCatalogue()[i].name;
}

std::string ActionNameForId(int id) {
  if (id < 0 || id >= kNumActions) return "action_" + std::to_string(id);
  return std::string(ActionCatalogue()[id].name);
}

StatusOr<ActionId> ActionFromName(std::string_view name) {
  for (const ActionInfo& info : ActionCatalogue()) {
    if (info.name == name) return info.id;
  }
  return InvalidArgumentError("unknown action '" + std::string(name) +
                              "' (expected a name such as sit_down or look_ahead)");
}

StatusOr<ActionId> ActionFromInt(int id) {
  if (id < 0 || id >= kNumActions) {
    return InvalidArgumentError("unknown action id " + std::to_string(id) +
                                " (valid ids are 0.." + std::to_string(kNumActions - 1) +
                                ")");
  }
  return static_cast<ActionId>(id);
}

ActionSet::ActionSet() {
  for (const ActionInfo& info : ActionCatalogue()) actions_.push_back(info.id);
  for (int i = 0; i < kNumActions; ++i) index_[i] = static_cast<int8_t>(i);
}

StatusOr<ActionSet> ActionSet::Create(std::vector<ActionId> actions) {
  if (actions.empty()) return InvalidArgumentError("the action set is empty");
  ActionSet set;
  set.actions_.clear();
  set.index_.fill(-1);
  for (ActionId id : actions) {
    const int i = static_cast<int>(id);
    if (i < 0 || i >= kNumActions) {
      return InvalidArgumentError("unknown action id " + std::to_string(i));
    }
    if (set.index_[i] >= 0) {
      return InvalidArgumentError("action '" + std::string(ActionName(id)) +
                                  "' is listed twice in the action set");
    }
    set.index_[i] = static_cast<int8_t>(set.actions_.size());
    set.actions_.push_back(id);
  }
  return set;
}

StatusOr<ActionSet> ActionSet::FromNames(std::span<const std::string> names) {
  std::vector<ActionId> ids;
  for (const std::string& name : names) {
    AIBO_ASSIGN_OR_RETURN(ActionId id, ActionFromName(name));
    ids.push_back(id);
  }
  return Create(std::move(ids));
}

}  // namespace aibo::learning
