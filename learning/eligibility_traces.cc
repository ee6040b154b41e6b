#include "learning/eligibility_traces.h"

namespace aibo::learning {

float EligibilityTraces::Get(StateKey key, int action) const {
  for (const Entry& e : entries_) {
    if (e.key == key && e.action == action) return e.trace;
  }
  return 0.0f;
}

void EligibilityTraces::Refresh(QTable* table) {
  if (generation_ == table->generation()) return;
  // Rows moved (the table grew): find them again by key. A row the table could
  // not make room for loses its trace; the table reports the failure.
  size_t kept = 0;
  for (Entry& e : entries_) {
    e.row = table->FindOrInsert(e.key);
    if (e.row != nullptr) entries_[kept++] = e;
  }
  entries_.resize(kept);
  generation_ = table->generation();
}

size_t EligibilityTraces::Step(QTable* table, StateKey key, float* row, int action,
                               float decay, float step) {
  Refresh(table);
  const float threshold = options_.threshold;
  const bool accumulate = options_.kind == TraceKind::kAccumulating;
  bool found = false;
  size_t out = 0;
  const size_t n = entries_.size();
  // Decay, drop, mark and apply in one pass over the (small) list.
  for (size_t i = 0; i < n; ++i) {
    Entry e = entries_[i];
    e.trace *= decay;
    if (e.key == key && e.action == action) {
      e.trace = accumulate ? e.trace + 1.0f : 1.0f;
      found = true;
    } else if (e.trace < threshold) {
      continue;
    }
    e.row[e.action] += step * e.trace;
    entries_[out++] = e;
  }
  entries_.resize(out);
  if (!found) {
    if (static_cast<int>(entries_.size()) >= options_.cap) {
      entries_.erase(entries_.begin());  // the oldest has decayed the most
    }
    row[action] += step;
    entries_.push_back(Entry{key, row, 1.0f, static_cast<uint8_t>(action)});
  }
  generation_ = table->generation();
  return entries_.size();
}

void EligibilityTraces::Apply(QTable* table, float step) {
  Refresh(table);
  for (const Entry& e : entries_) e.row[e.action] += step * e.trace;
}

}  // namespace aibo::learning
