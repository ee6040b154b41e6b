// The flat arrays a dream works on (learning/dreamer.h): episodes encoded into
// dense state numbers, and the generalization's links between states. Built by
// dream_encoding.h and dream_kernels.h, read by dream_sweeping.h. Plain data;
// a built Work is read concurrently by the workers of a pass.
#ifndef AIBO_LEARNING_DETAIL_DREAM_WORK_H_
#define AIBO_LEARNING_DETAIL_DREAM_WORK_H_

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <thread>
#include <vector>

#include "learning/dreamer.h"
#include "learning/q_table.h"
#include "learning/short_term_memory.h"

namespace aibo::learning::detail {

// One recorded transition, its states numbered within its episode.
struct Transition {
  uint32_t from;
  uint32_t to;
  float reward;
  uint8_t action;
  int8_t next_action;  // the action taken from `to` (SARSA's a'), -1 when none
  bool final;
};

// A (state, action) pair an episode updates, its state numbered in the episode.
struct Slot {
  uint32_t local;
  uint32_t action;
};
struct Neighbour {
  uint32_t state;
  float weight;
};

// Everything a pass needs, in flat arrays indexed by dense state numbers
// (visited states first, then the neighbours generalization added).
struct Work {
  int n = 0;  // actions
  std::vector<StateKey> keys;
  size_t visited = 0;
  std::vector<uint32_t> episode_begin;  // into transitions; size episodes + 1
  std::vector<uint32_t> local_begin;    // into local_state; size episodes + 1
  std::vector<uint32_t> local_state;    // episode-local state -> dense state
  std::vector<Transition> transitions;
  std::vector<int> bins;                  // visited states: num_sensors per state
  std::vector<ShortTermMemory> memories;  // visited states
  std::vector<bool> rewarded;             // visited states with reward entries
  std::vector<uint32_t> in_begin;         // generalization: sources of each state
  std::vector<Neighbour> in;
  // The (state, action) pairs an episode updates are known before any pass: the
  // ones it takes. Slot i of the change buffer always holds the same pair.
  std::vector<uint32_t> slot_begin;  // per episode; size episodes + 1
  std::vector<Slot> slots;
  std::vector<uint32_t> entry_begin;  // per visited (state, action); size + 1
  std::vector<uint32_t> entry_slots;  // the slots of each pair, in episode order
};

// caller is worker 0). f writes only to places owned by its chunk or worker.
template <typename F>
void ParallelFor(int threads, size_t chunks, const F& f) {
  std::atomic<size_t> next{0};
  auto work = [&](int worker) {
    for (size_t c; (c = next.fetch_add(1, std::memory_order_relaxed)) < chunks;) {
      f(worker, c);
    }
  };
  const int helpers = static_cast<int>(std::min<size_t>(threads, chunks)) - 1;
  std::vector<std::thread> pool;
  pool.reserve(std::max(helpers, 0));
  for (int i = 0; i < helpers; ++i) pool.emplace_back(work, i + 1);
  work(0);
  for (std::thread& t : pool) t.join();
}

inline bool Cancelled(const DreamOptions& o) {
  return o.cancel != nullptr && o.cancel->load(std::memory_order_relaxed);
}

}  // namespace aibo::learning::detail

#endif  // AIBO_LEARNING_DETAIL_DREAM_WORK_H_
