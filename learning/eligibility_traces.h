// EligibilityTraces: the sparse list of recently visited state-action pairs
// through which a TD error reaches back along the path (thesis section 2.3).
//
// Replacing (e = 1 on a visit) or accumulating (e += 1). Decay by gamma*lambda is
// applied lazily, at the start of the next update: until then the traces that
// produced the last update are intact, so feedback that arrives a moment after a
// step (praise while the next action runs) can be applied through exactly the
// same traces. Entries below the threshold are dropped, the list is capped
// (oldest dropped first), and it is cleared at episode end.
// Not thread-safe: owned by one learner.
#ifndef AIBO_LEARNING_ELIGIBILITY_TRACES_H_
#define AIBO_LEARNING_ELIGIBILITY_TRACES_H_

#include <cstdint>
#include <vector>

#include "learning/q_table.h"

namespace aibo::learning {

enum class TraceKind : uint8_t { kReplacing = 0, kAccumulating = 1 };

struct TraceOptions {
  TraceKind kind = TraceKind::kReplacing;
  float threshold = 1e-3f;  // entries whose trace falls below are dropped
  int cap = 1000;           // at most this many live entries
};

class EligibilityTraces {
 public:
  struct Entry {
    StateKey key;
    float* row;  // into the QTable; re-resolved when the table's generation changes
    float trace;
    uint8_t action;
  };

  explicit EligibilityTraces(TraceOptions options = {}) : options_(options) {
    entries_.reserve(64);
  }

  const TraceOptions& options() const { return options_; }
  size_t size() const { return entries_.size(); }
  bool empty() const { return entries_.empty(); }
  const std::vector<Entry>& entries() const { return entries_; }
  // Trace of (key, action), 0 when absent.
  float Get(StateKey key, int action) const;

  // One TD step: first multiplies every trace by `decay` (gamma*lambda, or 0 to
  // cut them after a non-greedy action), drops those below the threshold, marks
  // (key, action) visited, then adds step * e to Q for every live entry.
  // `row` is table->FindOrInsert(key). Returns the live entry count.
  size_t Step(QTable* table, StateKey key, float* row, int action, float decay,
              float step);

  // Adds step * e to Q for every live entry, traces unchanged (a correction
  // through the traces of the last Step).
  void Apply(QTable* table, float step);

  void Clear() { entries_.clear(); }
  // Replaces the list (state loading); rows are looked up on the next use.
  void Restore(std::vector<Entry> entries) {
    entries_ = std::move(entries);
    generation_ = ~uint64_t{0};
  }

 private:
  void Refresh(QTable* table);

  TraceOptions options_;
  std::vector<Entry> entries_;
  uint64_t generation_ = ~uint64_t{0};
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_ELIGIBILITY_TRACES_H_
