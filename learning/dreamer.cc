#include "learning/dreamer.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <queue>
#include <thread>

#include "learning/detail/key_index.h"

namespace aibo::learning {
namespace {

// Episodes, chunked so that a worker claims several at once; the chunking only
// affects scheduling, never the result.
constexpr size_t kEpisodesPerChunk = 64;
constexpr size_t kStatesPerChunk = 512;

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

// Count-based model of the recorded transitions for prioritized sweeping.
struct Model {
  struct Edge {
    uint32_t to;
    float reward;
    bool final;
    double probability;
  };
  std::vector<uint32_t> pair_state;  // per modelled (state, action) pair
  std::vector<uint8_t> pair_action;
  std::vector<uint32_t> edge_begin;  // size pairs + 1
  std::vector<Edge> edges;
  std::vector<uint32_t> pred_begin;  // per dense state: pairs that lead to it
  std::vector<uint32_t> preds;
};

// Runs f(worker, chunk) for chunk in [0, chunks) on `threads` workers (the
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

bool Cancelled(const DreamOptions& o) {
  return o.cancel != nullptr && o.cancel->load(std::memory_order_relaxed);
}

Status CheckOptions(const StateSpace& space, const TdParams& p, const QTable& start,
                    const DreamOptions& o) {
  if (start.num_actions() != space.actions().size()) {
    return InvalidArgumentError("start table has " + std::to_string(start.num_actions()) +
                                " actions but the state space has " +
                                std::to_string(space.actions().size()));
  }
  if (!(p.alpha > 0 && p.alpha <= 1)) {
    return InvalidArgumentError("td.alpha must be in (0, 1]");
  }
  if (!(p.gamma >= 0 && p.gamma <= 1) || !(p.lambda >= 0 && p.lambda <= 1)) {
    return InvalidArgumentError("td.gamma and td.lambda must be in [0, 1]");
  }
  return ValidateDreamOptions(space, o);
}

}  // namespace

Status ValidateDreamOptions(const StateSpace& space, const DreamOptions& o) {
  if (o.max_passes < 0) return InvalidArgumentError("max_passes must be >= 0");
  if (!(o.tolerance >= 0)) return InvalidArgumentError("tolerance must be >= 0");
  if (o.threads < 0) return InvalidArgumentError("threads must be >= 0");
  if (o.planning_updates < 0) {
    return InvalidArgumentError("planning_updates must be >= 0");
  }
  if (!o.rbf_width.empty() &&
      o.rbf_width.size() != static_cast<size_t>(space.num_sensors())) {
    return InvalidArgumentError("rbf_width lists " + std::to_string(o.rbf_width.size()) +
                                " widths for " + std::to_string(space.num_sensors()) +
                                " sensors");
  }
  for (double w : o.rbf_width) {
    if (!(w >= 0 && std::isfinite(w))) {
      return InvalidArgumentError("rbf_width entries must be finite and >= 0");
    }
  }
  if (!(o.fading_decay > 0 && o.fading_decay <= 1)) {
    return InvalidArgumentError("fading_decay must be in (0, 1]");
  }
  if (o.fading_slots < 0 || o.fading_slots > space.memory_length()) {
    return InvalidArgumentError("fading_slots must be in [0, " +
                                std::to_string(space.memory_length()) + "]");
  }
  return Status::Ok();
}

namespace {

class Encoder {
 public:
  // RewardModel::Rewards scans the final entries, so the states entries reward
  // reaching are collected once.
  Encoder(const StateSpace& space, const RewardModel& reward, Work* work)
      : space_(space), work_(work), bins_(space.num_sensors()) {
    bool inserted;
    for (const RewardEntry& e : reward.List()) rewarded_.Insert(e.key.state, &inserted);
  }

  StateSpace& space() { return space_; }

  // The dense number of a visited state, recording its bins, its memory and
  // whether the reward model rewards reaching it.
  StatusOr<uint32_t> Visit(std::span<const double> raw, const ShortTermMemory& memory) {
    AIBO_RETURN_IF_ERROR(space_.Discretize(raw, bins_));
    const StateKey key = space_.Key(bins_, memory);
    bool inserted;
    const uint32_t dense = index_.Insert(key, &inserted);
    if (inserted) {
      work_->keys.push_back(key);
      work_->bins.insert(work_->bins.end(), bins_.begin(), bins_.end());
      work_->memories.push_back(memory);
      work_->rewarded.push_back(rewarded_.Contains(key));
    }
    return dense;
  }

  // The dense number of any state (a neighbour need not have been visited).
  uint32_t Intern(std::span<const int> bins, const ShortTermMemory& memory) {
    const StateKey key = space_.Key(bins, memory);
    bool inserted;
    const uint32_t dense = index_.Insert(key, &inserted);
    if (inserted) work_->keys.push_back(key);
    return dense;
  }

 private:
  StateSpace space_;
  Work* work_;
  std::vector<int> bins_;
  detail::KeyIndex index_;
  detail::KeyIndex rewarded_;
};

Status Flatten(std::span<const DreamEpisode* const> episodes, const RewardModel& reward,
               Encoder* enc, Work* w, std::vector<bool>* seen_actions) {
  const ActionSet& actions = enc->space().actions();
  const int memory_length = enc->space().memory_length();
  std::vector<uint32_t> local_of;  // dense -> local, valid when stamp matches
  std::vector<uint32_t> stamp;
  auto local = [&](uint32_t dense, uint32_t episode) {
    if (dense >= local_of.size()) {
      local_of.resize(dense + 1);
      stamp.resize(dense + 1, ~uint32_t{0});
    }
    if (stamp[dense] != episode) {
      stamp[dense] = episode;
      local_of[dense] =
          static_cast<uint32_t>(w->local_state.size() - w->local_begin.back());
      w->local_state.push_back(dense);
    }
    return local_of[dense];
  };
  std::vector<uint64_t> touched;  // per local state, a bit per action taken there
  w->episode_begin.push_back(0);
  w->local_begin.push_back(0);
  w->slot_begin.push_back(0);
  for (size_t e = 0; e < episodes.size(); ++e) {
    const DreamEpisode& ep = *episodes[e];
    const uint32_t id = static_cast<uint32_t>(e);
    auto context = [&](size_t step) {
      return "episode " + std::to_string(e) +
             (step == 0 ? std::string(" start frame")
                        : " step " + std::to_string(step - 1));
    };
    ShortTermMemory memory(memory_length);
    StatusOr<uint32_t> first = enc->Visit(ep.start_raw, memory);
    if (!first.ok()) return first.status().WithContext(context(0));
    uint32_t from = local(*first, id);
    StateKey from_key = w->keys[*first];
    for (size_t i = 0; i < ep.steps.size(); ++i) {
      const int a = actions.IndexOf(ep.steps[i].action);
      if (a < 0) {
        return InvalidArgumentError(context(i + 1) + ": action '" +
                                    std::string(ActionName(ep.steps[i].action)) +
                                    "' is not enabled in this learner");
      }
      (*seen_actions)[a] = true;
      memory.Push(a);
      StatusOr<uint32_t> next = enc->Visit(ep.steps[i].raw, memory);
      if (!next.ok()) return next.status().WithContext(context(i + 1));
      const StateKey to_key = w->keys[*next];
      // As the live learner does, only states with entries are looked up.
      const Reward r = w->rewarded[*next]
                           ? reward.Lookup(TransitionKey{true, from_key, a, to_key})
                           : Reward{};
      const uint32_t to = local(*next, id);
      if (i > 0 && !w->transitions.back().final) {
        w->transitions.back().next_action = static_cast<int8_t>(a);
      }
      w->transitions.push_back(Transition{from, to, static_cast<float>(r.value),
                                          static_cast<uint8_t>(a), -1, r.final()});
      from = to;
      from_key = to_key;
    }
    const uint32_t locals =
        static_cast<uint32_t>(w->local_state.size()) - w->local_begin.back();
    touched.assign(locals, 0);
    for (size_t i = w->episode_begin.back(); i < w->transitions.size(); ++i) {
      touched[w->transitions[i].from] |= uint64_t{1} << w->transitions[i].action;
    }
    for (uint32_t l = 0; l < locals; ++l) {
      for (uint64_t bits = touched[l]; bits != 0; bits &= bits - 1) {
        w->slots.push_back(Slot{l, static_cast<uint32_t>(std::countr_zero(bits))});
      }
    }
    w->episode_begin.push_back(static_cast<uint32_t>(w->transitions.size()));
    w->local_begin.push_back(static_cast<uint32_t>(w->local_state.size()));
    w->slot_begin.push_back(static_cast<uint32_t>(w->slots.size()));
  }
  w->visited = w->keys.size();
  // Counting sort of the slots by pair; slots are numbered in episode order.
  const size_t entries = w->visited * w->n;
  w->entry_begin.assign(entries + 1, 0);
  std::vector<uint32_t> entry_of(w->slots.size());
  for (size_t e = 0; e + 1 < w->slot_begin.size(); ++e) {
    const uint32_t* dense = &w->local_state[w->local_begin[e]];
    for (uint32_t i = w->slot_begin[e]; i < w->slot_begin[e + 1]; ++i) {
      entry_of[i] = dense[w->slots[i].local] * w->n + w->slots[i].action;
      ++w->entry_begin[entry_of[i] + 1];
    }
  }
  for (size_t i = 0; i < entries; ++i) w->entry_begin[i + 1] += w->entry_begin[i];
  w->entry_slots.resize(w->slots.size());
  std::vector<uint32_t> fill(w->entry_begin.begin(), w->entry_begin.end() - 1);
  for (uint32_t i = 0; i < w->slots.size(); ++i) w->entry_slots[fill[entry_of[i]]++] = i;
  return Status::Ok();
}

ShortTermMemory MakeMemory(const int* slots, int length) {
  ShortTermMemory m(length);
  for (int i = length - 1; i >= 0; --i) {
    if (slots[i] >= 0) m.Push(slots[i]);
  }
  return m;
}

// The RBF kernel of one sensor over its bins: K = G G^T for Gaussian features
// G[b][j] = exp(-(b - j)^2 / width^2) centred on every bin and cut at 2 widths,
// so K(b, b') falls off as a Gaussian of standard deviation `width` in b - b'.
// Being a Gram matrix, K (and any sum of such kernels) is positive definite,
// which keeps the batch passes convergent; a plain truncated Gaussian is not, and
// summed along several axes it makes the passes oscillate.
std::vector<double> SensorKernel(int radix, double width, int* reach) {
  const int r = std::max(1, static_cast<int>(std::ceil(2.0 * width)));
  std::vector<double> g(static_cast<size_t>(radix) * radix, 0.0);
  for (int b = 0; b < radix; ++b) {
    for (int j = std::max(0, b - r); j <= std::min(radix - 1, b + r); ++j) {
      g[b * radix + j] =
          std::exp(-static_cast<double>((b - j) * (b - j)) / (width * width));
    }
  }
  std::vector<double> k(static_cast<size_t>(radix) * radix, 0.0);
  for (int b = 0; b < radix; ++b) {
    for (int c = 0; c < radix; ++c) {
      double sum = 0;
      for (int j = 0; j < radix; ++j) sum += g[b * radix + j] * g[c * radix + j];
      k[b * radix + c] = sum;
    }
  }
  *reach = std::min(radix - 1, 2 * r);
  return k;
}

// Builds, for every state, the visited states whose updates reach it and with
// what weight. The similarity of two states is a sum of kernels: the identity
// (a state is itself), one RBF kernel per blended sensor between states that
// differ only in that sensor's bin, and per fading slot j one between states
// whose memories differ only in slot j (weight fading_decay^(M - j) for a
// different action, 1 for the same). Weights are symmetric, so the sources of
// t are its neighbours among the visited states.
void BuildGeneralization(const DreamOptions& o, const std::vector<bool>& seen_actions,
                         Encoder* enc, Work* w) {
  const StateSpace& space = enc->space();
  const int ns = space.num_sensors();
  const int m = space.memory_length();
  std::vector<bool> gate(ns, false);
  std::vector<int> gate_of(ns, -1);
  for (int i = 0; i < ns; ++i) {
    if (const auto& mask = space.sensor(i).mask) {
      gate_of[i] = space.SensorIndex(mask->gate);
      gate[gate_of[i]] = true;
    }
  }
  std::vector<std::vector<double>> kernel(ns);
  std::vector<int> reach(ns, 0);
  if (o.rbf) {
    for (int i = 0; i < ns; ++i) {
      const Discretizer& d = space.sensor(i).discretizer;
      const double width = !d.continuous() || gate[i] ? 0.0
                           : o.rbf_width.empty()      ? 1.0
                                                      : o.rbf_width[i];
      if (width > 0 && d.radix() > 1)
        kernel[i] = SensorKernel(d.radix(), width, &reach[i]);
    }
  }
  std::vector<int> symbols{-1};
  for (int a = 0; a < static_cast<int>(seen_actions.size()); ++a) {
    if (seen_actions[a]) symbols.push_back(a);
  }
  const int fading_slots = o.fading_memory ? o.fading_slots : 0;

  struct Link {
    uint32_t target;
    Neighbour source;
  };
  std::vector<Link> links;
  std::vector<int> bins(ns);
  int slots[ShortTermMemory::kMaxLength];
  for (uint32_t s = 0; s < w->visited; ++s) {
    const int* own = &w->bins[static_cast<size_t>(s) * ns];
    const ShortTermMemory& memory = w->memories[s];
    double self = 1.0 + fading_slots;
    for (int i = 0; i < ns; ++i) {
      if (!kernel[i].empty())
        self += kernel[i][own[i] * (space.sensor(i).discretizer.radix() + 1)];
    }
    links.push_back(Link{s, Neighbour{s, static_cast<float>(self)}});
    for (int i = 0; i < ns; ++i) {
      if (kernel[i].empty()) continue;
      // A masked sensor reads its preset bin: it has no neighbours to blend with.
      if (gate_of[i] >= 0 && own[gate_of[i]] == space.sensor(i).mask->gate_bin) continue;
      const int radix = space.sensor(i).discretizer.radix();
      std::copy(own, own + ns, bins.begin());
      for (int b = std::max(0, own[i] - reach[i]);
           b <= std::min(radix - 1, own[i] + reach[i]); ++b) {
        if (b == own[i]) continue;
        bins[i] = b;
        links.push_back(
            Link{enc->Intern(bins, memory),
                 Neighbour{s, static_cast<float>(kernel[i][own[i] * radix + b])}});
      }
    }
    std::copy(own, own + ns, bins.begin());
    for (int j = m - fading_slots; j < m; ++j) {
      for (int k = 0; k < m; ++k) slots[k] = memory.at(k);
      const float weight = static_cast<float>(std::pow(o.fading_decay, m - j));
      for (int symbol : symbols) {
        if (symbol == memory.at(j)) continue;
        // Empty slots only ever sit at the old end of the memory.
        if (symbol < 0 && j + 1 < m && memory.at(j + 1) >= 0) continue;
        if (symbol >= 0 && j > 0 && memory.at(j - 1) < 0) continue;
        slots[j] = symbol;
        links.push_back(
            Link{enc->Intern(bins, MakeMemory(slots, m)), Neighbour{s, weight}});
      }
    }
  }
  // Counting sort by target keeps each target's sources in generation order.
  const size_t states = w->keys.size();
  w->in_begin.assign(states + 1, 0);
  for (const Link& l : links) ++w->in_begin[l.target + 1];
  for (size_t t = 0; t < states; ++t) w->in_begin[t + 1] += w->in_begin[t];
  w->in.resize(links.size());
  std::vector<uint32_t> fill(w->in_begin.begin(), w->in_begin.end() - 1);
  for (const Link& l : links) w->in[fill[l.target]++] = l.source;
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

struct Scratch {
  struct Trace {
    uint32_t local;
    uint8_t action;
    float trace;
  };
  std::vector<float> q;
  std::vector<Trace> traces;
};

// SARSA(lambda) over episode e against the pass's table `v`, on a private copy of
// the episode's rows; writes the changes it made to its slots of `change`.
void ReplayEpisode(const Work& w, size_t e, const float* v, const TdParams& p, Scratch* s,
                   float* change) {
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
    for (Scratch::Trace tr : s->traces) {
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
      s->traces.push_back(Scratch::Trace{t.from, t.action, 1.0f});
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

// Prioritized sweeping over the model; returns the backups made.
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

}  // namespace

bool EpisodeFilter::Matches(const DreamEpisode& episode) const {
  if (episode.end_time_micros < since_micros) return false;
  if (!outcomes.empty() &&
      std::find(outcomes.begin(), outcomes.end(), episode.outcome) == outcomes.end()) {
    return false;
  }
  return modes.empty() ||
         std::find(modes.begin(), modes.end(), episode.mode) != modes.end();
}

StatusOr<DreamResult> Dream(const StateSpace& space, const RewardModel& reward,
                            const TdParams& params, const QTable& start,
                            std::span<const DreamEpisode> episodes,
                            const DreamOptions& options) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point began = Clock::now();
  auto seconds_since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  AIBO_RETURN_IF_ERROR(CheckOptions(space, params, start, options));
  const int threads =
      options.threads > 0
          ? options.threads
          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  auto cancelled = [] { return CancelledError("the dream was cancelled"); };

  std::vector<const DreamEpisode*> chosen;
  for (const DreamEpisode& e : episodes) {
    if (options.filter.Matches(e)) chosen.push_back(&e);
  }
  DreamResult result{start};
  result.episodes = chosen.size();
  if (chosen.empty()) {
    result.converged = true;
    result.seconds = seconds_since(began);
    return result;
  }

  Work w;
  w.n = start.num_actions();
  Encoder enc(space, reward, &w);
  std::vector<bool> seen_actions(w.n, false);
  AIBO_RETURN_IF_ERROR(Flatten(chosen, reward, &enc, &w, &seen_actions));
  const bool generalize =
      options.rbf || (options.fading_memory && options.fading_slots > 0);
  if (generalize) BuildGeneralization(options, seen_actions, &enc, &w);
  if (Cancelled(options)) return cancelled();
  Model model;
  if (options.model_replay) model = BuildModel(w);
  result.transitions = w.transitions.size();

  const int n = w.n;
  const size_t states = w.keys.size();
  std::vector<float> v(states * n);
  for (size_t s = 0; s < states; ++s) {
    const float* row = start.Find(w.keys[s]);
    if (row != nullptr) {
      std::copy_n(row, n, &v[s * n]);
    } else {
      std::fill_n(&v[s * n], n, start.initial_value());
    }
  }

  const size_t num_episodes = chosen.size();
  const size_t episode_chunks =
      (num_episodes + kEpisodesPerChunk - 1) / kEpisodesPerChunk;
  const size_t state_chunks = (states + kStatesPerChunk - 1) / kStatesPerChunk;
  const size_t visited_chunks = (w.visited + kStatesPerChunk - 1) / kStatesPerChunk;
  std::vector<float> change(w.slots.size());
  std::vector<double> sum(generalize ? w.visited * n : 0);
  std::vector<double> chunk_max(state_chunks);
  std::vector<Scratch> scratch(threads);
  auto visits = [&](size_t entry) {
    return static_cast<double>(w.entry_begin[entry + 1] - w.entry_begin[entry]);
  };
  // Pairs of states past the visited ones have no entries at all.
  auto visited_pair = [&](size_t entry) {
    return entry < w.visited * n && w.entry_begin[entry + 1] > w.entry_begin[entry];
  };
  // Which pairs an episode updates is fixed, so the generalization's weighted
  // visit counts (the denominators of its averages) are too.
  std::vector<double> den(generalize ? states * n : 0);
  if (generalize) {
    ParallelFor(threads, state_chunks, [&](int, size_t c) {
      const size_t end = std::min(states, (c + 1) * kStatesPerChunk);
      for (size_t t = c * kStatesPerChunk; t < end; ++t) {
        for (uint32_t k = w.in_begin[t]; k < w.in_begin[t + 1]; ++k) {
          for (int a = 0; a < n; ++a) {
            den[t * n + a] += w.in[k].weight * visits(size_t{w.in[k].state} * n + a);
          }
        }
      }
    });
  }
  const Clock::time_point passes_began = Clock::now();

  for (int pass = 0; pass < options.max_passes; ++pass) {
    std::atomic<bool> stop{false};
    ParallelFor(threads, episode_chunks, [&](int worker, size_t c) {
      if (stop.load(std::memory_order_relaxed)) return;
      if (Cancelled(options)) {
        stop = true;
        return;
      }
      const size_t end = std::min(num_episodes, (c + 1) * kEpisodesPerChunk);
      for (size_t e = c * kEpisodesPerChunk; e < end; ++e) {
        ReplayEpisode(w, e, v.data(), params, &scratch[worker], change.data());
      }
    });
    if (stop || Cancelled(options)) return cancelled();

    // Each pair's changes are summed in episode order: the same bits whatever
    // the thread count.
    std::fill(chunk_max.begin(), chunk_max.end(), 0.0);
    ParallelFor(threads, visited_chunks, [&](int, size_t c) {
      double largest = 0;
      const size_t end = std::min(w.visited, (c + 1) * kStatesPerChunk) * n;
      for (size_t at = c * kStatesPerChunk * n; at < end; ++at) {
        double total = 0;
        for (uint32_t k = w.entry_begin[at]; k < w.entry_begin[at + 1]; ++k) {
          total += change[w.entry_slots[k]];
        }
        if (generalize) {
          sum[at] = total;
        } else if (w.entry_begin[at + 1] > w.entry_begin[at]) {
          const float before = v[at];
          v[at] = static_cast<float>(before + total / visits(at));
          largest = std::max(largest, std::abs(static_cast<double>(v[at]) - before));
        }
      }
      chunk_max[c] = largest;
    });
    if (generalize) {
      ParallelFor(threads, state_chunks, [&](int, size_t c) {
        double largest = 0;
        const size_t end = std::min(states, (c + 1) * kStatesPerChunk);
        for (size_t t = c * kStatesPerChunk; t < end; ++t) {
          double num[64] = {};
          for (uint32_t k = w.in_begin[t]; k < w.in_begin[t + 1]; ++k) {
            const double weight = w.in[k].weight;
            const double* source = &sum[static_cast<size_t>(w.in[k].state) * n];
            for (int a = 0; a < n; ++a) num[a] += weight * source[a];
          }
          for (int a = 0; a < n; ++a) {
            // Pairs the episodes never visit take their sources' values below.
            if (den[t * n + a] <= 0 || !visited_pair(t * n + a)) continue;
            const float before = v[t * n + a];
            v[t * n + a] = static_cast<float>(before + num[a] / den[t * n + a]);
            largest =
                std::max(largest, std::abs(static_cast<double>(v[t * n + a]) - before));
          }
        }
        chunk_max[c] = largest;
      });
      // A pair no episode visits has no value of its own to correct: it takes
      // the weighted average of its sources' values. (Blending their changes
      // instead would move it by however far the sources moved from their own
      // start, e.g. below zero when an over-estimated source comes down.)
      // Sources are visited pairs, all updated above, so this reads settled
      // values and the result does not depend on the thread count.
      ParallelFor(threads, state_chunks, [&](int, size_t c) {
        double largest = chunk_max[c];
        const size_t end = std::min(states, (c + 1) * kStatesPerChunk);
        for (size_t t = c * kStatesPerChunk; t < end; ++t) {
          double num[64] = {};
          bool any = false;
          for (int a = 0; a < n; ++a) any |= den[t * n + a] > 0 && !visited_pair(t * n + a);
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
            if (den[t * n + a] <= 0 || visited_pair(t * n + a)) continue;
            const float before = v[t * n + a];
            v[t * n + a] = static_cast<float>(num[a] / den[t * n + a]);
            largest =
                std::max(largest, std::abs(static_cast<double>(v[t * n + a]) - before));
          }
        }
        chunk_max[c] = largest;
      });
    }
    result.max_change = *std::max_element(chunk_max.begin(), chunk_max.end());
    result.passes = pass + 1;
    result.updates += w.transitions.size();
    result.converged = result.max_change < options.tolerance;
    if (options.progress) {
      DreamProgress progress;
      progress.pass = result.passes;
      progress.episodes_done = num_episodes * result.passes;
      progress.updates = result.updates;
      progress.max_change = result.max_change;
      progress.eta_seconds = result.converged
                                 ? 0.0
                                 : seconds_since(passes_began) / result.passes *
                                       (options.max_passes - result.passes);
      options.progress(progress);
    }
    if (result.converged) break;
  }
  if (Cancelled(options)) return cancelled();

  if (options.model_replay && options.planning_updates > 0) {
    result.planning_updates = Sweep(model, params, options, n, &v);
    if (Cancelled(options)) return cancelled();
  }

  // Rows of states outside the dream stay as they were; a state new to the table
  // is added only when the dream moved one of its values off the initial one.
  for (size_t s = 0; s < states; ++s) {
    const float* row = &v[s * n];
    if (float* old = result.table.FindMutable(w.keys[s])) {
      std::copy_n(row, n, old);
      continue;
    }
    const bool initial =
        std::all_of(row, row + n, [&](float q) { return q == start.initial_value(); });
    if (!initial) std::copy_n(row, n, result.table.FindOrInsert(w.keys[s]));
  }
  result.states = states;
  result.seconds = seconds_since(began);
  return result;
}

StatusOr<DreamResult> Dream(const DreamInputs& inputs,
                            std::span<const DreamEpisode> episodes,
                            const DreamOptions& options) {
  return Dream(inputs.space, inputs.reward, inputs.params, inputs.table, episodes,
               options);
}

}  // namespace aibo::learning
