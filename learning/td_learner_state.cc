// TdLearner's saved state (SaveState/LoadState): the byte format snapshots
// hold, kept apart from the learning so the format reads in one place.
#include <cstring>

#include "learning/detail/bytes.h"
#include "learning/td_learner.h"

namespace aibo::learning {
namespace {

constexpr char kStateMagic[8] = {'A', 'I', 'B', 'O', 'T', 'D', 'L', '1'};
constexpr uint8_t kParamsTag = 'P';
constexpr uint8_t kPathTag = 'E';
constexpr uint8_t kEndingTag = 'J';
constexpr uint8_t kRecentTag = 'R';

void PutMemory(detail::ByteWriter* w, const ShortTermMemory& m) {
  for (int i = 0; i < ShortTermMemory::kMaxLength; ++i) {
    w->Put<int8_t>(static_cast<int8_t>(i < m.length() ? m.at(i) : -1));
  }
}

bool GetMemory(detail::ByteReader* r, int length, int num_actions, ShortTermMemory* m) {
  int8_t slots[ShortTermMemory::kMaxLength];
  if (!r->GetBytes(slots, sizeof slots)) return false;
  ShortTermMemory out(length);
  for (int i = length - 1; i >= 0; --i) {
    if (slots[i] >= num_actions) return false;
    if (slots[i] >= 0) out.Push(slots[i]);
  }
  *m = out;
  return true;
}

}  // namespace

std::string TdLearner::SaveState() const {
  std::string out;
  detail::ByteWriter w(&out);
  w.PutBytes(kStateMagic, sizeof kStateMagic);
  w.Put<uint32_t>(q_.num_actions());
  w.Put<uint32_t>(space_.num_sensors());
  w.Put<uint32_t>(space_.memory_length());
  w.Put<uint64_t>(episode_);
  w.Put<uint32_t>(step_);
  w.Put<uint8_t>(has_state_);
  w.Put<uint64_t>(current_);
  for (int b : bins_) w.Put<int32_t>(b);
  PutMemory(&w, memory_);
  w.Put<uint8_t>(pending_.active);
  w.Put<int32_t>(pending_.action);
  w.Put<uint8_t>(static_cast<uint8_t>(pending_.source));
  w.Put<uint8_t>(pending_.greedy);
  w.Put<uint64_t>(pending_.from);
  PutMemory(&w, pending_.memory_before);
  w.Put<uint8_t>(last_.valid);
  w.Put<uint64_t>(last_.previous);
  w.Put<int32_t>(last_.action);
  w.Put<uint8_t>(static_cast<uint8_t>(last_.source));
  w.Put<double>(last_.target);
  w.Put<uint8_t>(last_.applied);
  w.Put<double>(last_.reward);
  w.Put<float>(last_.decay);
  uint64_t rng[4];
  rng_.GetState(rng);
  for (uint64_t v : rng) w.Put<uint64_t>(v);
  w.Put<uint64_t>(traces_.size());
  for (const EligibilityTraces::Entry& e : traces_.entries()) {
    w.Put<uint64_t>(e.key);
    w.Put<uint8_t>(e.action);
    w.Put<float>(e.trace);
  }
  reward_.Save(&w);
  w.Put<uint64_t>(q_.num_states());
  q_.ForEach([&](StateKey key, const float* row) {
    w.Put<uint64_t>(key);
    w.PutBytes(row, q_.num_actions() * sizeof(float));
  });
  // The live parameters last (states saved before they were kept end here).
  const LiveParams p = *live_params();
  w.Put<uint8_t>(kParamsTag);
  for (double v :
       {p.alpha, p.gamma, p.lambda, p.beta, p.epsilon, p.remote_control_reward})
    w.Put<double>(v);
  // The episode's path, when kept (states saved before it was kept end above).
  if (!path_.empty()) {
    w.Put<uint8_t>(kPathTag);
    w.Put<uint64_t>(path_.size());
    for (uint64_t h : path_) w.Put<uint64_t>(h);
  }
  // The steps kept for a delayed judgement, when there are any.
  if (!recent_.empty()) {
    w.Put<uint8_t>(kRecentTag);
    w.Put<uint64_t>(recent_.size());
    for (const Recent& k : recent_) {
      w.Put<uint8_t>(k.key.has_previous);
      w.Put<uint64_t>(k.key.previous);
      w.Put<int32_t>(k.key.action);
      w.Put<uint64_t>(k.key.state);
      w.Put<int64_t>(k.arrived);
      w.Put<uint64_t>(k.path_before);
    }
  }
  // An ending open to judgement, when there is one.
  if (ending_.open) {
    w.Put<uint8_t>(kEndingTag);
    w.Put<uint64_t>(ending_.episode);
    w.Put<uint64_t>(ending_.key.previous);
    w.Put<int32_t>(ending_.key.action);
    w.Put<uint64_t>(ending_.key.state);
  }
  return out;
}

Status TdLearner::LoadState(std::string_view bytes) {
  detail::ByteReader r(bytes);
  auto truncated = [] { return DataLossError("learner state is truncated"); };
  char magic[sizeof kStateMagic];
  if (!r.GetBytes(magic, sizeof magic) ||
      std::memcmp(magic, kStateMagic, sizeof magic) != 0) {
    return InvalidArgumentError("bytes are not a saved TD learner state");
  }
  uint32_t actions = 0, sensors = 0, memory = 0;
  if (!r.Get(&actions) || !r.Get(&sensors) || !r.Get(&memory)) return truncated();
  if (actions != static_cast<uint32_t>(q_.num_actions()) ||
      sensors != static_cast<uint32_t>(space_.num_sensors()) ||
      memory != static_cast<uint32_t>(space_.memory_length())) {
    return InvalidArgumentError("saved state has " + std::to_string(actions) +
                                " actions, " + std::to_string(sensors) +
                                " sensors, memory " + std::to_string(memory) +
                                "; this learner has " + std::to_string(q_.num_actions()) +
                                ", " + std::to_string(space_.num_sensors()) + ", " +
                                std::to_string(space_.memory_length()));
  }
  const int n = static_cast<int>(actions);
  const int m = static_cast<int>(memory);
  uint64_t episode;
  uint32_t step;
  uint8_t has_state, p_active, p_source, p_greedy, l_valid, l_source, l_applied;
  StateKey current, p_from, l_previous;
  int32_t p_action, l_action;
  double l_target, l_reward;
  float l_decay;
  std::vector<int> bins(sensors);
  ShortTermMemory mem(m), p_mem(m);
  if (!r.Get(&episode) || !r.Get(&step) || !r.Get(&has_state) || !r.Get(&current)) {
    return truncated();
  }
  for (int& b : bins) {
    int32_t v;
    if (!r.Get(&v)) return truncated();
    b = v;
  }
  if (!GetMemory(&r, m, n, &mem) || !r.Get(&p_active) || !r.Get(&p_action) ||
      !r.Get(&p_source) || !r.Get(&p_greedy) || !r.Get(&p_from) ||
      !GetMemory(&r, m, n, &p_mem) || !r.Get(&l_valid) || !r.Get(&l_previous) ||
      !r.Get(&l_action) || !r.Get(&l_source) || !r.Get(&l_target) || !r.Get(&l_applied) ||
      !r.Get(&l_reward) || !r.Get(&l_decay)) {
    return truncated();
  }
  if (p_action < 0 || p_action >= n || l_action < 0 || l_action >= n || p_source > 2 ||
      l_source > 2) {
    return DataLossError("learner state holds an action or source out of range");
  }
  uint64_t rng[4];
  for (uint64_t& v : rng) {
    if (!r.Get(&v)) return truncated();
  }
  uint64_t num_traces;
  if (!r.Get(&num_traces) || num_traces > r.remaining()) return truncated();
  std::vector<EligibilityTraces::Entry> traces;
  for (uint64_t i = 0; i < num_traces; ++i) {
    EligibilityTraces::Entry e{};
    if (!r.Get(&e.key) || !r.Get(&e.action) || !r.Get(&e.trace)) return truncated();
    if (e.action >= n) return DataLossError("a saved trace names an action out of range");
    traces.push_back(e);
  }
  RewardModel reward(reward_.options());
  if (Status loaded = reward.Load(&r); !loaded.ok()) {
    return DataLossError("learner state: " + loaded.message());
  }
  uint64_t states;
  if (!r.Get(&states) || states > r.remaining()) return truncated();
  QTable::Options table_options = q_.options();
  table_options.reserve_states = static_cast<size_t>(states);
  QTable q(n, table_options);
  std::vector<float> row(n);
  for (uint64_t i = 0; i < states; ++i) {
    StateKey key;
    if (!r.Get(&key) || !r.GetBytes(row.data(), n * sizeof(float))) return truncated();
    AIBO_RETURN_IF_ERROR(q.Put(key, row.data()));
  }
  std::optional<LiveParams> live;
  if (r.remaining() != 0) {
    uint8_t tag = 0;
    LiveParams p;
    if (!r.Get(&tag) || tag != kParamsTag || !r.Get(&p.alpha) || !r.Get(&p.gamma) ||
        !r.Get(&p.lambda) || !r.Get(&p.beta) || !r.Get(&p.epsilon) ||
        !r.Get(&p.remote_control_reward)) {
      return DataLossError("learner state has a malformed parameter block");
    }
    live = p;
  }
  // Optional blocks, each at most once and in this order: the path, the recent
  // steps, the ending.
  std::vector<uint64_t> path;
  std::vector<Recent> recent;
  Ending ending;
  uint8_t tag = 0;
  if (r.remaining() != 0 && !r.Get(&tag)) return truncated();
  if (tag == kPathTag) {
    uint64_t steps = 0;
    if (!r.Get(&steps) || steps > kMaxPath || steps * sizeof(uint64_t) > r.remaining()) {
      return DataLossError("learner state has a malformed episode path block");
    }
    path.resize(steps);
    for (uint64_t& h : path) {
      if (!r.Get(&h)) return truncated();
    }
    tag = 0;
    if (r.remaining() != 0 && !r.Get(&tag)) return truncated();
  }
  if (tag == kRecentTag) {
    uint64_t steps = 0;
    if (!r.Get(&steps) || steps > kMaxRecent) {
      return DataLossError("learner state has a malformed recent steps block");
    }
    recent.resize(steps);
    for (Recent& k : recent) {
      uint8_t has_previous = 0;
      if (!r.Get(&has_previous) || !r.Get(&k.key.previous) || !r.Get(&k.key.action) ||
          !r.Get(&k.key.state) || !r.Get(&k.arrived) || !r.Get(&k.path_before)) {
        return truncated();
      }
      k.key.has_previous = has_previous != 0;
      if (has_previous > 1 || (k.key.has_previous ? k.key.action < 0 || k.key.action >= n
                                                  : k.key.action != -1)) {
        return DataLossError("learner state has a recent step with an action out of range");
      }
    }
    tag = 0;
    if (r.remaining() != 0 && !r.Get(&tag)) return truncated();
  }
  if (tag == kEndingTag) {
    int32_t action = -1;
    if (!r.Get(&ending.episode) || !r.Get(&ending.key.previous) || !r.Get(&action) ||
        !r.Get(&ending.key.state) || action < 0 || action >= n) {
      return DataLossError("learner state has a malformed ending block");
    }
    ending.open = true;
    ending.key.has_previous = true;
    ending.key.action = action;
    tag = 0;
  }
  if (tag != 0) {
    return DataLossError(
        "learner state has a malformed episode path, recent steps or ending block "
        "(unknown tag " +
        std::to_string(tag) + ")");
  }
  if (r.remaining() != 0) return DataLossError("learner state has trailing bytes");
  for (const EligibilityTraces::Entry& e : traces) {
    if (q.Find(e.key) == nullptr)
      return DataLossError("a saved trace names an unknown state");
  }

  TdParams live_td;
  PolicyParams live_policy;
  RewardOptions live_reward;
  if (live) {
    Status valid = WithLive(*live, &live_td, &live_policy, &live_reward);
    if (!valid.ok()) return DataLossError("learner state: " + valid.message());
  }
  // Everything parsed: commit. Marks are derived from the reward model.
  AIBO_RETURN_IF_ERROR(MarkFromRewards(reward, &q));
  q_ = std::move(q);
  traces_.Restore(std::move(traces));
  reward_ = std::move(reward);
  if (live) {
    params_ = live_td;
    policy_ = live_policy;
    reward_.set_options(live_reward);
  }
  rng_.SetState(rng);
  path_ = std::move(path);
  recent_ = std::move(recent);
  ending_ = ending;
  episode_ = episode;
  step_ = step;
  has_state_ = has_state != 0;
  current_ = current;
  bins_ = std::move(bins);
  memory_ = mem;
  pending_ = Pending{p_active != 0, p_action, static_cast<ActionSource>(p_source),
                     p_greedy != 0, p_from,   p_mem};
  last_ =
      Last{l_valid != 0, l_previous,     l_action, static_cast<ActionSource>(l_source),
           l_target,     l_applied != 0, l_reward, l_decay};
  return Status::Ok();
}

}  // namespace aibo::learning
