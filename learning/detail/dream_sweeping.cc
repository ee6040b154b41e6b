#include "learning/detail/dream_sweeping.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <queue>
#include <utility>

namespace aibo::learning::detail {
namespace {

// Episodes, chunked so that a worker claims several at once; the chunking only
// affects scheduling, never the result.
constexpr size_t kEpisodesPerChunk = 64;
constexpr size_t kStatesPerChunk = 512;

}  // namespace

BatchPasses::BatchPasses(const Work& w, const TdParams& params, bool generalize,
                         int threads)
    : w_(w),
      params_(params),
      generalize_(generalize),
      threads_(threads),
      num_episodes_(w.episode_begin.size() - 1),
      states_(w.keys.size()),
      episode_chunks_((num_episodes_ + kEpisodesPerChunk - 1) / kEpisodesPerChunk),
      state_chunks_((states_ + kStatesPerChunk - 1) / kStatesPerChunk),
      visited_chunks_((w.visited + kStatesPerChunk - 1) / kStatesPerChunk),
      change_(w.slots.size()),
      sum_(generalize ? w.visited * w.n : 0),
      chunk_max_(state_chunks_),
      scratch_(threads),
      den_(generalize ? states_ * w.n : 0) {
  const int n = w.n;
  // Which pairs an episode updates is fixed, so the generalization's weighted
  // visit counts (the denominators of its averages) are too.
  if (generalize_) {
    ParallelFor(threads_, state_chunks_, [&](int, size_t c) {
      const size_t end = std::min(states_, (c + 1) * kStatesPerChunk);
      for (size_t t = c * kStatesPerChunk; t < end; ++t) {
        for (uint32_t k = w.in_begin[t]; k < w.in_begin[t + 1]; ++k) {
          for (int a = 0; a < n; ++a) {
            den_[t * n + a] += w.in[k].weight * visits(size_t{w.in[k].state} * n + a);
          }
        }
      }
    });
  }
}

bool BatchPasses::Run(const DreamOptions& options, std::vector<float>* values,
                      double* max_change) {
  const Work& w = w_;
  const int n = w.n;
  std::vector<float>& v = *values;
  std::atomic<bool> stop{false};
  ParallelFor(threads_, episode_chunks_, [&](int worker, size_t c) {
    if (stop.load(std::memory_order_relaxed)) return;
    if (Cancelled(options)) {
      stop = true;
      return;
    }
    const size_t end = std::min(num_episodes_, (c + 1) * kEpisodesPerChunk);
    for (size_t e = c * kEpisodesPerChunk; e < end; ++e) {
      ReplayEpisode(e, v.data(), &scratch_[worker], change_.data());
    }
  });
  if (stop || Cancelled(options)) return false;

  // Each pair's changes are summed in episode order: the same bits whatever
  // the thread count.
  std::fill(chunk_max_.begin(), chunk_max_.end(), 0.0);
  ParallelFor(threads_, visited_chunks_, [&](int, size_t c) {
    double largest = 0;
    const size_t end = std::min(w.visited, (c + 1) * kStatesPerChunk) * n;
    for (size_t at = c * kStatesPerChunk * n; at < end; ++at) {
      double total = 0;
      for (uint32_t k = w.entry_begin[at]; k < w.entry_begin[at + 1]; ++k) {
        total += change_[w.entry_slots[k]];
      }
      if (generalize_) {
        sum_[at] = total;
      } else if (w.entry_begin[at + 1] > w.entry_begin[at]) {
        const float before = v[at];
        v[at] = static_cast<float>(before + total / visits(at));
        largest = std::max(largest, std::abs(static_cast<double>(v[at]) - before));
      }
    }
    chunk_max_[c] = largest;
  });
  if (generalize_) {
    ParallelFor(threads_, state_chunks_, [&](int, size_t c) {
      double largest = 0;
      const size_t end = std::min(states_, (c + 1) * kStatesPerChunk);
      for (size_t t = c * kStatesPerChunk; t < end; ++t) {
        double num[64] = {};
        for (uint32_t k = w.in_begin[t]; k < w.in_begin[t + 1]; ++k) {
          const double weight = w.in[k].weight;
          const double* source = &sum_[static_cast<size_t>(w.in[k].state) * n];
          for (int a = 0; a < n; ++a) num[a] += weight * source[a];
        }
        for (int a = 0; a < n; ++a) {
          // Pairs the episodes never visit take their sources' values below.
          if (den_[t * n + a] <= 0 || !visited_pair(t * n + a)) continue;
          const float before = v[t * n + a];
          v[t * n + a] = static_cast<float>(before + num[a] / den_[t * n + a]);
          largest =
              std::max(largest, std::abs(static_cast<double>(v[t * n + a]) - before));
        }
      }
      chunk_max_[c] = largest;
    });
    // A pair no episode visits has no value of its own to correct: it takes
    // the weighted average of its sources' values. (Blending their changes
    // instead would move it by however far the sources moved from their own
    // start, e.g. below zero when an over-estimated source comes down.)
    // Sources are visited pairs, all updated above, so this reads settled
    // values and the result does not depend on the thread count.
    ParallelFor(threads_, state_chunks_, [&](int, size_t c) {
      double largest = chunk_max_[c];
      const size_t end = std::min(states_, (c + 1) * kStatesPerChunk);
      for (size_t t = c * kStatesPerChunk; t < end; ++t) {
        double num[64] = {};
        bool any = false;
        for (int a = 0; a < n; ++a)
          any |= den_[t * n + a] > 0 && !visited_pair(t * n + a);
        if (!any) continue;
        for (uint32_t k = w.in_begin[t]; k < w.in_begin[t + 1]; ++k) {
          const size_t source = static_cast<size_t>(w.in[k].state) * n;
          for (int a = 0; a < n; ++a) {
            // Only visited pairs are read: unvisited ones are being written.
            const double seen = visits(source + a);
            if (seen > 0) num[a] += w.in[k].weight * seen * v[source + a];
          }
        }
        for (int a = 0; a < n; ++a) {
          if (den_[t * n + a] <= 0 || visited_pair(t * n + a)) continue;
          const float before = v[t * n + a];
          v[t * n + a] = static_cast<float>(num[a] / den_[t * n + a]);
          largest =
              std::max(largest, std::abs(static_cast<double>(v[t * n + a]) - before));
        }
      }
      chunk_max_[c] = largest;
    });
  }
  *max_change = *std::max_element(chunk_max_.begin(), chunk_max_.end());
  return true;
}

// SARSA(lambda) over episode e against the pass's table `v`, on a private copy of
// the episode's rows; writes the changes it made to its slots of `change`.
void BatchPasses::ReplayEpisode(size_t e, const float* v, Scratch* s,
                                float* change) const {
  const Work& w = w_;
  const TdParams& p = params_;
  const int n = w.n;
  const uint32_t* dense = &w.local_state[w.local_begin[e]];
  const size_t locals = w.local_begin[e + 1] - w.local_begin[e];
  s->q.resize(locals * n);
  for (size_t l = 0; l < locals; ++l) {
    std::copy_n(v + static_cast<size_t>(dense[l]) * n, n, &s->q[l * n]);
  }
  s->traces.clear();
  const float gamma = static_cast<float>(p.gamma);
  const float decay = static_cast<float>(p.gamma * p.lambda);
  const float alpha = static_cast<float>(p.alpha);
  const float threshold = p.traces.threshold;
  const bool accumulate = p.traces.kind == TraceKind::kAccumulating;
  const size_t cap = static_cast<size_t>(std::max(p.traces.cap, 1));
  float* q = s->q.data();
  for (uint32_t i = w.episode_begin[e]; i < w.episode_begin[e + 1]; ++i) {
    const Transition& t = w.transitions[i];
    const float* next = q + static_cast<size_t>(t.to) * n;
    float target = t.reward;
    if (!t.final) {
      target += gamma * (t.next_action >= 0 ? next[t.next_action]
                                            : *std::max_element(next, next + n));
    }
    const float step = alpha * (target - q[static_cast<size_t>(t.from) * n + t.action]);
    // As EligibilityTraces::Step: decay, drop, mark the visit, apply.
    bool found = false;
    size_t live = 0;
    for (Trace tr : s->traces) {
      tr.trace *= decay;
      if (tr.local == t.from && tr.action == t.action) {
        tr.trace = accumulate ? tr.trace + 1.0f : 1.0f;
        found = true;
      } else if (tr.trace < threshold) {
        continue;
      }
      q[static_cast<size_t>(tr.local) * n + tr.action] += step * tr.trace;
      s->traces[live++] = tr;
    }
    s->traces.resize(live);
    if (!found) {
      if (s->traces.size() >= cap) s->traces.erase(s->traces.begin());
      q[static_cast<size_t>(t.from) * n + t.action] += step;
      s->traces.push_back(Trace{t.from, t.action, 1.0f});
    }
    // A state that is final under today's reward model ends the episode there;
    // what the robot did afterwards is learnt as a fresh start.
    if (t.final) s->traces.clear();
  }
  for (uint32_t i = w.slot_begin[e]; i < w.slot_begin[e + 1]; ++i) {
    const Slot slot = w.slots[i];
    change[i] = q[static_cast<size_t>(slot.local) * n + slot.action] -
                v[static_cast<size_t>(dense[slot.local]) * n + slot.action];
  }
}

Model BuildModel(const Work& w) {
  struct Record {
    uint64_t pair;
    uint32_t to;
    float reward;
    bool final;
  };
  std::vector<Record> records;
  records.reserve(w.transitions.size());
  for (size_t e = 0; e + 1 < w.episode_begin.size(); ++e) {
    const uint32_t* dense = &w.local_state[w.local_begin[e]];
    for (uint32_t i = w.episode_begin[e]; i < w.episode_begin[e + 1]; ++i) {
      const Transition& t = w.transitions[i];
      records.push_back(Record{uint64_t{dense[t.from]} * w.n + t.action, dense[t.to],
                               t.reward, t.final});
    }
  }
  // The reward of a (state, action, next state) is one look-up, so equal keys
  // carry equal rewards and the order within them does not matter.
  std::stable_sort(records.begin(), records.end(), [](const Record& a, const Record& b) {
    return a.pair != b.pair ? a.pair < b.pair : a.to < b.to;
  });
  Model m;
  for (size_t i = 0; i < records.size();) {
    size_t end = i;
    while (end < records.size() && records[end].pair == records[i].pair) ++end;
    m.pair_state.push_back(static_cast<uint32_t>(records[i].pair / w.n));
    m.pair_action.push_back(static_cast<uint8_t>(records[i].pair % w.n));
    m.edge_begin.push_back(static_cast<uint32_t>(m.edges.size()));
    const double total = static_cast<double>(end - i);
    for (size_t j = i; j < end;) {
      size_t same = j;
      while (same < end && records[same].to == records[j].to) ++same;
      m.edges.push_back(Model::Edge{records[j].to, records[j].reward, records[j].final,
                                    static_cast<double>(same - j) / total});
      j = same;
    }
    i = end;
  }
  m.edge_begin.push_back(static_cast<uint32_t>(m.edges.size()));
  m.pred_begin.assign(w.keys.size() + 1, 0);
  for (const Model::Edge& e : m.edges) ++m.pred_begin[e.to + 1];
  for (size_t s = 0; s < w.keys.size(); ++s) m.pred_begin[s + 1] += m.pred_begin[s];
  m.preds.resize(m.edges.size());
  std::vector<uint32_t> fill(m.pred_begin.begin(), m.pred_begin.end() - 1);
  for (uint32_t p = 0; p + 1 < m.edge_begin.size(); ++p) {
    for (uint32_t k = m.edge_begin[p]; k < m.edge_begin[p + 1]; ++k) {
      m.preds[fill[m.edges[k].to]++] = p;
    }
  }
  return m;
}

uint64_t Sweep(const Model& m, const TdParams& p, const DreamOptions& o, int n,
               std::vector<float>* values) {
  float* v = values->data();
  auto backup = [&](uint32_t pair) {
    double value = 0;
    for (uint32_t k = m.edge_begin[pair]; k < m.edge_begin[pair + 1]; ++k) {
      const Model::Edge& e = m.edges[k];
      const float* next = v + static_cast<size_t>(e.to) * n;
      value += e.probability *
               (e.reward + (e.final ? 0.0 : p.gamma * *std::max_element(next, next + n)));
    }
    return value;
  };
  auto at = [&](uint32_t pair) -> float& {
    return v[static_cast<size_t>(m.pair_state[pair]) * n + m.pair_action[pair]];
  };
  using Entry = std::pair<double, uint32_t>;  // (priority, pair); ties by pair
  std::priority_queue<Entry> queue;
  const size_t pairs = m.pair_state.size();
  std::vector<double> priority(pairs, 0.0);
  const double theta = std::max(o.tolerance, 1e-12);
  for (uint32_t pair = 0; pair < pairs; ++pair) {
    const double error = std::abs(backup(pair) - at(pair));
    if (error > theta) {
      priority[pair] = error;
      queue.emplace(error, pair);
    }
  }
  uint64_t done = 0;
  while (!queue.empty() && done < static_cast<uint64_t>(o.planning_updates)) {
    const auto [prio, pair] = queue.top();
    queue.pop();
    if (prio != priority[pair]) continue;  // superseded by a later push
    if ((done & 1023) == 0 && Cancelled(o)) break;
    at(pair) = static_cast<float>(backup(pair));
    priority[pair] = 0;
    ++done;
    const uint32_t state = m.pair_state[pair];
    for (uint32_t k = m.pred_begin[state]; k < m.pred_begin[state + 1]; ++k) {
      const uint32_t pred = m.preds[k];
      const double error = std::abs(backup(pred) - at(pred));
      if (error > theta && error > priority[pred]) {
        priority[pred] = error;
        queue.emplace(error, pred);
      }
    }
  }
  return done;
}

}  // namespace aibo::learning::detail
