#include "clients/teacher/actions.h"

#include <algorithm>

namespace aibo::teacher {
namespace {

constexpr std::string_view kNames[kNumActions] = {
    "do_nothing",         "sit_down",
    "stand_up",           "lie_down",
    "walk_forward",       "walk_backward",
    "look_down",          "look_up",
    "turn_right",         "turn_left",
    "look_right",         "look_left",
    "look_up_left",       "look_up_right",
    "look_down_left",     "look_down_right",
    "walk_forward_left",  "walk_forward_right",
    "walk_backward_left", "walk_backward_right",
    "search_pink_ball",   "sing_happy_song",
    "sing_sad_song",      "look_ahead",
};

}  // namespace

std::string ActionName(int id) {
  if (id < 0 || id >= kNumActions) return "action_" + std::to_string(id);
  return std::string(kNames[id]);
}

StatusOr<int> ActionByName(std::string_view name) {
  for (int i = 0; i < kNumActions; ++i) {
    if (kNames[i] == name) return i;
  }
  return InvalidArgumentError("unknown action '" + std::string(name) +
                              "' (Table 3 names, e.g. sit_down, turn_left)");
}

PolicyChoice ClassifyChoice(std::span<const float> probabilities, int chosen) {
  if (chosen < 0 || chosen >= static_cast<int>(probabilities.size()))
    return PolicyChoice::kUnknown;
  const auto [lo, hi] = std::minmax_element(probabilities.begin(), probabilities.end());
  if (*hi - *lo < 1e-6f) return PolicyChoice::kNoPreference;
  return probabilities[chosen] < *hi - 1e-6f ? PolicyChoice::kExploring
                                             : PolicyChoice::kBest;
}

}  // namespace aibo::teacher
