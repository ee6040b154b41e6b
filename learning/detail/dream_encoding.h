// Encoding for a dream: flattens the recorded episodes into a Work, re-encoding
// every raw frame with the memory of the recorded actions and looking up every
// transition's reward in the current reward model. One Encoder per dream; not
// thread-safe.
#ifndef AIBO_LEARNING_DETAIL_DREAM_ENCODING_H_
#define AIBO_LEARNING_DETAIL_DREAM_ENCODING_H_

#include <cstdint>
#include <span>
#include <vector>

#include "common/status.h"
#include "learning/detail/dream_work.h"
#include "learning/detail/key_index.h"
#include "learning/dreamer.h"
#include "learning/reward_model.h"
#include "learning/state_space.h"

namespace aibo::learning::detail {

class Encoder {
 public:
  // Copies `space` (encoding updates its counters). REQUIRES: work outlives it.
  Encoder(const StateSpace& space, const RewardModel& reward, Work* work);

  StateSpace& space() { return space_; }

  // The dense number of a visited state, recording its bins, its memory and
  // whether the reward model rewards reaching it.
  StatusOr<uint32_t> Visit(std::span<const double> raw, const ShortTermMemory& memory);
  // The dense number of any state (a neighbour need not have been visited).
  uint32_t Intern(std::span<const int> bins, const ShortTermMemory& memory);

 private:
  StateSpace space_;
  Work* work_;
  std::vector<int> bins_;
  detail::KeyIndex index_;
  detail::KeyIndex rewarded_;
};

// Appends `episodes` to *w (empty but for w->n), visited states first, and
// marks in *seen_actions (w->n entries) the actions they take. INVALID_ARGUMENT
// naming the episode and step for a frame the space refuses or an action not
// enabled.
Status Flatten(std::span<const DreamEpisode* const> episodes, const RewardModel& reward,
               Encoder* enc, Work* w, std::vector<bool>* seen_actions);

}  // namespace aibo::learning::detail

#endif  // AIBO_LEARNING_DETAIL_DREAM_ENCODING_H_
