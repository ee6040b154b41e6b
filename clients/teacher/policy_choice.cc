#include "clients/teacher/policy_choice.h"

#include <algorithm>

namespace aibo::teacher {

PolicyChoice ClassifyChoice(std::span<const float> probabilities, int chosen) {
  if (chosen < 0 || chosen >= static_cast<int>(probabilities.size()))
    return PolicyChoice::kUnknown;
  const auto [lo, hi] = std::minmax_element(probabilities.begin(), probabilities.end());
  if (*hi - *lo < 1e-6f) return PolicyChoice::kNoPreference;
  return probabilities[chosen] < *hi - 1e-6f ? PolicyChoice::kExploring
                                             : PolicyChoice::kBest;
}

}  // namespace aibo::teacher
