#include "learning/td_learner.h"

#include <algorithm>
#include <sstream>

#include "learning/dreamer.h"

namespace aibo::learning {

TdLearner::TdLearner(StateSpace space, const LearnerConfig& config,
                     const LearnerOptions& options)
    : space_(std::move(space)),
      untried_below_taught_(config.untried_below_taught),
      params_(config.td),
      policy_(config.policy),
      reward_(config.reward),
      q_(space_.actions().size(),
         QTable::Options{config.td.initial_q, options.reserve_states,
                         options.max_table_bytes}),
      traces_(config.td.traces),
      rng_(options.seed),
      clock_(options.clock),
      bins_(space_.num_sensors(), 0),
      memory_(space_.memory_length()),
      // Without a clock every step arrives at 0: there is no delay to measure.
      delay_(options.clock != nullptr ? config.feedback_delay : FeedbackDelay{}) {
  pending_.memory_before = memory_;
  // MakeLearner refuses fill_unvisited over hashed keys, which have no neighbours.
  for (const std::string& name : config.fill_unvisited) {
    const int i = space_.SensorIndex(name);
    if (i >= 0 && !space_.hashed()) fill_.push_back(i);
  }
}

Status TdLearner::SetParams(const TdParams& td, const PolicyParams& policy,
                            const RewardOptions& reward) {
  LearnerConfig check;
  check.td = td;
  check.policy = policy;
  check.reward = reward;
  check.memory_length = space_.memory_length();
  AIBO_RETURN_IF_ERROR(ValidateConfig(check));
  if (reward.final_key != reward_.options().final_key) {
    return FailedPreconditionError(
        "reward.final_key cannot change on a live learner; re-derive from the log "
        "instead");
  }
  if (reward.rc_key != reward_.options().rc_key) {
    return FailedPreconditionError(
        "reward.rc_key cannot change on a live learner; re-derive from the log "
        "instead");
  }
  params_ = td;
  policy_ = policy;
  reward_.set_options(reward);
  return Status::Ok();
}

std::optional<LiveParams> TdLearner::live_params() const {
  LiveParams p;
  p.alpha = params_.alpha;
  p.gamma = params_.gamma;
  p.lambda = params_.lambda;
  p.beta = policy_.beta;
  p.epsilon = policy_.epsilon;
  p.remote_control_reward = reward_.options().remote_control_reward;
  return p;
}

Status TdLearner::WithLive(const LiveParams& p, TdParams* td, PolicyParams* policy,
                           RewardOptions* reward) const {
  *td = params_;
  td->alpha = p.alpha;
  td->gamma = p.gamma;
  td->lambda = p.lambda;
  *policy = policy_;
  policy->beta = p.beta;
  policy->epsilon = p.epsilon;
  *reward = reward_.options();
  reward->remote_control_reward = p.remote_control_reward;
  LearnerConfig check;
  check.td = *td;
  check.policy = *policy;
  check.reward = *reward;
  check.memory_length = space_.memory_length();
  return ValidateConfig(check);
}

Status TdLearner::SetLiveParams(const LiveParams& p) {
  TdParams td;
  PolicyParams policy;
  RewardOptions reward;
  AIBO_RETURN_IF_ERROR(WithLive(p, &td, &policy, &reward));
  return SetParams(td, policy, reward);
}

Status TdLearner::CopyDreamInputs(std::unique_ptr<DreamInputs>* out) const {
  *out = std::make_unique<DreamInputs>(DreamInputs{space_, reward_, params_, q_});
  return Status::Ok();
}

Status TdLearner::ReplaceTable(QTable table) {
  if (table.num_actions() != q_.num_actions()) {
    return InvalidArgumentError("table has " + std::to_string(table.num_actions()) +
                                " actions; this learner has " +
                                std::to_string(q_.num_actions()));
  }
  AIBO_RETURN_IF_ERROR(MarkFromRewards(reward_, &table));
  q_ = std::move(table);
  // The traces' row pointers point into the old table, and the new one's
  // generation may happen to equal the one they were resolved under.
  traces_.Restore(traces_.entries());
  return Status::Ok();
}

double TdLearner::MaxQ(StateKey s) const {
  const float* row = q_.Find(s);
  if (!fill_.empty() && !Learnt(row)) {
    float q[64];
    const std::span<float> out(q, q_.num_actions());
    FillFromNeighbours(s, out);
    return *std::max_element(out.begin(), out.end());
  }
  if (row == nullptr) return q_.initial_value();
  if (Taught(row)) return TaughtMax(row);
  return *std::max_element(row, row + q_.num_actions());
}

double TdLearner::TaughtMax(const float* row) const {
  // RankUntriedBelowTaught puts the untried actions below every other value,
  // so the maximum is the tried actions' unless none was tried.
  const float initial = q_.initial_value();
  bool tried = false;
  float best = 0;
  for (int a = 0; a < q_.num_actions(); ++a) {
    if (row[a] == initial) continue;
    best = tried ? std::max(best, row[a]) : row[a];
    tried = true;
  }
  if (tried) return best;
  return initial - std::max(0.0, reward_.options().remote_control_reward);
}

double TdLearner::QAt(StateKey s, int action) const {
  const float* row = q_.Find(s);
  if ((!fill_.empty() && !Learnt(row)) || Taught(row)) {
    float q[64];
    RowOrInitial(s, std::span<float>(q, q_.num_actions()));
    return q[action];
  }
  return row == nullptr ? q_.initial_value() : row[action];
}

bool TdLearner::Learnt(const float* row) const {
  if (row == nullptr) return false;
  const float initial = q_.initial_value();
  return std::any_of(row, row + q_.num_actions(), [&](float v) { return v != initial; });
}

bool TdLearner::FillFromNeighbours(StateKey s, std::span<float> out) const {
  int count = 0;
  std::fill(out.begin(), out.end(), 0.0f);
  for (int sensor : fill_) {
    for (int delta : {-1, 1}) {
      const std::optional<StateKey> n = space_.Neighbour(s, sensor, delta);
      if (!n) continue;
      const float* row = q_.Find(*n);
      if (!Learnt(row)) continue;
      for (size_t a = 0; a < out.size(); ++a) out[a] += row[a];
      ++count;
    }
  }
  if (count == 0) {
    std::fill(out.begin(), out.end(), q_.initial_value());
    return false;
  }
  for (float& v : out) v /= static_cast<float>(count);
  return true;
}

bool TdLearner::RowOrInitial(StateKey s, std::span<float> out) const {
  const float* row = q_.Find(s);
  if (!fill_.empty() && !Learnt(row)) return FillFromNeighbours(s, out);
  if (row == nullptr) {
    std::fill(out.begin(), out.end(), q_.initial_value());
  } else {
    std::copy(row, row + out.size(), out.begin());
    if (Taught(row)) RankUntriedBelowTaught(out);
  }
  return false;
}

void TdLearner::RankUntriedBelowTaught(std::span<float> values) const {
  const float initial = q_.initial_value();
  float lowest = initial;
  for (float v : values) lowest = std::min(lowest, v);
  const float below =
      lowest - static_cast<float>(std::max(0.0, reward_.options().remote_control_reward));
  for (float& v : values) {
    if (v == initial) v = below;
  }
}

float* TdLearner::RowToLearn(StateKey s) {
  if (fill_.empty()) return q_.FindOrInsert(s);
  float* row = q_.FindMutable(s);
  if (Learnt(row)) return row;
  // The neighbours are read before inserting: an insertion may move every row.
  float q[64];
  const std::span<float> values(q, q_.num_actions());
  const bool filled = FillFromNeighbours(s, values);
  row = q_.FindOrInsert(s);
  if (filled && row != nullptr) std::copy(values.begin(), values.end(), row);
  return row;
}

double TdLearner::Update(StateKey s, int action, double target, float decay) {
  float* row = RowToLearn(s);
  if (row == nullptr) return 0.0;
  const double delta = target - row[action];
  traces_.Step(&q_, s, row, action, decay, static_cast<float>(params_.alpha * delta));
  return delta;
}

void TdLearner::Replay(StateKey s, int action, const Reward& reward, bool terminal,
                       StateKey next) {
  for (int k = 0; k < params_.instant_replays; ++k) {
    const double target = reward.value + (terminal ? 0.0 : params_.gamma * MaxQ(next));
    float* row = RowToLearn(s);
    if (row == nullptr) return;
    row[action] += static_cast<float>(params_.alpha * (target - row[action]));
  }
}

StatusOr<StepResult> TdLearner::Observe(std::span<const double> raw) {
  if (q_.growth_failed()) return q_.status();
  int bins[StateSpace::kMaxSensors];
  std::span<int> b(bins, space_.num_sensors());
  AIBO_RETURN_IF_ERROR(space_.Discretize(raw, b));
  const StateKey next = space_.Key(b, memory_);
  std::copy(b.begin(), b.end(), bins_.begin());

  StepResult result;
  result.episode = episode_;
  result.time_micros = Now();
  result.state = next;
  if (!pending_.active) {
    // A frame with no action behind it: the episode's start, or the world
    // changing while the robot waits. The state moves; nothing is learnt.
    result.previous = has_state_ ? current_ : next;
    result.step = step_;
    if (!has_state_) {
      NotePath(TransitionKey{false, 0, -1, next});
      NoteRecent(TransitionKey{false, 0, -1, next}, result.time_micros, 0);
    } else if (next != current_) {
      NoteRecent(last_.valid ? TransitionKey{true, last_.previous, last_.action, next}
                             : TransitionKey{false, 0, -1, next},
                 result.time_micros, path_.size());
    }
    current_ = next;
    has_state_ = true;
    return result;
  }

  const Pending p = pending_;
  pending_.active = false;
  ++step_;
  if (p.source == ActionSource::kPerson) {
    reward_.RecordRemoteControl(TransitionKey{true, p.from, p.action, next});
    MarkRewardState(next);
    if (reward_.options().rc_key == FinalKey::kTransition) Mark(p.from, kTaughtMark);
  }
  // One look-up of the next state's row serves the reward check and max Q.
  const float* next_row = q_.Find(next);
  const Reward reward = StepReward(p, next, next_row);
  // A final entry not confirmed enough to end the episode is a reward on a
  // step the episode goes on from (RewardOptions::confirm_finals).
  const bool final = reward.terminal();
  NoteRecent(TransitionKey{true, p.from, p.action, next}, result.time_micros,
             path_.size());
  NotePath(TransitionKey{true, p.from, p.action, next});
  const double max_next =
      next_row != nullptr && (fill_.empty() || Learnt(next_row))
          ? (Taught(next_row) ? TaughtMax(next_row)
                              : *std::max_element(next_row, next_row + q_.num_actions()))
          : MaxQ(next);
  const float gl = static_cast<float>(params_.gamma * params_.lambda);
  const float decay = params_.algorithm == Algorithm::kWatkinsQ && !p.greedy ? 0.0f : gl;

  last_ = Last{true, p.from, p.action, p.source, 0.0, false, reward.value, decay};
  double td_error = 0.0;
  if (params_.algorithm == Algorithm::kWatkinsQ || final) {
    const double target = reward.value + (final ? 0.0 : params_.gamma * max_next);
    td_error = Update(p.from, p.action, target, decay);
    last_.applied = true;
    last_.target = target;
  }
  if (p.source == ActionSource::kPerson) Replay(p.from, p.action, reward, final, next);
  current_ = next;
  has_state_ = true;

  result.transition = true;
  result.step = step_;
  result.previous = p.from;
  result.action = space_.actions().at(p.action);
  result.source = p.source;
  result.reward = reward;
  result.td_error = td_error;
  result.live_traces = traces_.size();
  if (final) {
    result.episode_ended = true;
    result.outcome =
        reward.kind == RewardKind::kPositiveFinal ? Outcome::kSuccess : Outcome::kFailure;
    EndEpisode(result.outcome);
    ending_ = Ending{true, result.episode, TransitionKey{true, p.from, p.action, next}};
  }
  if (q_.growth_failed()) return q_.status();
  return result;
}

Reward TdLearner::StepReward(const Pending& p, StateKey next,
                             const float* next_row) const {
  if (next_row == nullptr || (QTable::Marks(next_row) & kRewardMark) == 0)
    return Reward{};
  const Reward r = reward_.Lookup(TransitionKey{true, p.from, p.action, next});
  if (r.final() && p.source == ActionSource::kPerson &&
      !reward_.options().finals_judge_commands) {
    // The person's own step: Observe has just recorded where it led.
    return Reward{reward_.options().remote_control_reward, RewardKind::kRemoteControl};
  }
  return r;
}

Status TdLearner::CheckCanAct() const {
  if (!has_state_) {
    return FailedPreconditionError(
        "episode " + std::to_string(episode_) +
        " has no observed state yet; send a sensor frame first");
  }
  if (pending_.active) {
    return FailedPreconditionError(
        "action '" + std::string(ActionName(space_.actions().at(pending_.action))) +
        "' is still running; its result must be observed first");
  }
  return Status::Ok();
}

Status TdLearner::ProposeInto(Choice* choice) {
  AIBO_RETURN_IF_ERROR(CheckCanAct());
  const int n = q_.num_actions();
  float q[64];
  RowOrInitial(current_, std::span<float>(q, n));
  choice->probabilities.resize(n);
  ActionProbabilities(policy_, std::span<const float>(q, n), choice->probabilities);
  choice->index = SampleIndex(choice->probabilities, &rng_);
  choice->action = space_.actions().at(choice->index);
  choice->greedy = IsGreedy(std::span<const float>(q, n), choice->index);
  return Status::Ok();
}

Status TdLearner::ChooseInto(Choice* choice) {
  if (q_.growth_failed()) return q_.status();
  AIBO_RETURN_IF_ERROR(ProposeInto(choice));
  Commit(choice->index, ActionSource::kPolicy, choice->greedy);
  if (q_.growth_failed()) return q_.status();
  return Status::Ok();
}

Status TdLearner::Act(ActionId action, ActionSource source) {
  const int index = space_.actions().IndexOf(action);
  if (index < 0) {
    return InvalidArgumentError("action '" + std::string(ActionName(action)) +
                                "' is not enabled in this learner");
  }
  if (q_.growth_failed()) return q_.status();
  AIBO_RETURN_IF_ERROR(CheckCanAct());
  // Greedy in the values the learner reads for the state, a missing row included.
  float q[64];
  const std::span<float> values(q, q_.num_actions());
  RowOrInitial(current_, values);
  Commit(index, source, IsGreedy(values, index));
  if (q_.growth_failed()) return q_.status();
  return Status::Ok();
}

void TdLearner::Commit(int index, ActionSource source, bool greedy) {
  if (last_.valid && !last_.applied) {
    // SARSA(lambda): the next action is known, so the waiting update can run.
    const double target = last_.reward + params_.gamma * QAt(current_, index);
    Update(last_.previous, last_.action, target, last_.decay);
    last_.applied = true;
    last_.target = target;
  }
  pending_.active = true;
  pending_.action = index;
  pending_.source = source;
  pending_.greedy = greedy;
  pending_.from = current_;
  pending_.memory_before = memory_;
  memory_.Push(index);
}

void TdLearner::Mark(StateKey state, uint32_t bit) {
  if (float* row = q_.FindOrInsert(state))
    QTable::SetMarks(row, QTable::Marks(row) | bit);
}

Status TdLearner::MarkFromRewards(const RewardModel& reward, QTable* q) {
  auto mark = [q](StateKey state, uint32_t bit) -> Status {
    float* row = q->FindOrInsert(state);
    if (row == nullptr) return q->status();
    QTable::SetMarks(row, QTable::Marks(row) | bit);
    return Status::Ok();
  };
  for (const RewardEntry& e : reward.List()) {
    AIBO_RETURN_IF_ERROR(mark(e.key.state, kRewardMark));
    if (e.kind == RewardKind::kRemoteControl && e.keyed_on_transition &&
        e.key.has_previous) {
      AIBO_RETURN_IF_ERROR(mark(e.key.previous, kTaughtMark));
    }
  }
  return Status::Ok();
}

Status TdLearner::RemoveRewardEntry(uint64_t id) {
  AIBO_ASSIGN_OR_RETURN(const RewardEntry removed, reward_.Entry(id));
  AIBO_RETURN_IF_ERROR(reward_.Remove(id));
  auto clear = [this](StateKey state, uint32_t bit) {
    if (float* row = q_.FindMutable(state))
      QTable::SetMarks(row, QTable::Marks(row) & ~bit);
  };
  if (!reward_.Rewards(removed.key.state)) clear(removed.key.state, kRewardMark);
  if (removed.key.has_previous && !reward_.Teaches(removed.key.previous)) {
    clear(removed.key.previous, kTaughtMark);
  }
  return Status::Ok();
}

void TdLearner::EndEpisode(Outcome) {
  if (last_.valid && !last_.applied) {
    Update(last_.previous, last_.action, last_.reward + params_.gamma * MaxQ(current_),
           last_.decay);
  }
  traces_.Clear();
  memory_.Clear();
  has_state_ = false;
  pending_.active = false;
  last_ = Last{};
  path_.clear();
  recent_.clear();
  ending_ = Ending{};
  ++episode_;
  step_ = 0;
}

void TdLearner::Interrupt() {
  if (pending_.active) {
    memory_ = pending_.memory_before;
    pending_.active = false;
  }
  if (last_.valid && !last_.applied) {
    Update(last_.previous, last_.action, last_.reward + params_.gamma * MaxQ(current_),
           last_.decay);
  }
  last_ = Last{};
}

StatusOr<std::vector<float>> TdLearner::QValues() const {
  if (!has_state_) {
    return FailedPreconditionError("no current state: episode " +
                                   std::to_string(episode_) +
                                   " has no observed sensor frame yet");
  }
  std::vector<float> q(q_.num_actions());
  RowOrInitial(current_, q);
  return q;
}

StatusOr<StateKey> TdLearner::KeyFor(std::span<const double> raw,
                                     std::span<const ActionId> memory,
                                     std::vector<int>* bins) {
  if (static_cast<int>(memory.size()) > space_.memory_length()) {
    return InvalidArgumentError("memory lists " + std::to_string(memory.size()) +
                                " actions but the learner remembers " +
                                std::to_string(space_.memory_length()));
  }
  ShortTermMemory m(space_.memory_length());
  for (size_t i = memory.size(); i-- > 0;) {
    const int index = space_.actions().IndexOf(memory[i]);
    if (index < 0) {
      return InvalidArgumentError("memory action '" + std::string(ActionName(memory[i])) +
                                  "' is not enabled in this learner");
    }
    m.Push(index);
  }
  bins->resize(space_.num_sensors());
  AIBO_RETURN_IF_ERROR(space_.Discretize(raw, *bins));
  return space_.Key(*bins, m);
}

StatusOr<std::vector<float>> TdLearner::QValues(std::span<const double> raw,
                                                std::span<const ActionId> memory) {
  std::vector<int> bins;
  AIBO_ASSIGN_OR_RETURN(StateKey key, KeyFor(raw, memory, &bins));
  std::vector<float> q(q_.num_actions());
  RowOrInitial(key, q);
  return q;
}

Explanation TdLearner::MakeExplanation(StateKey key, std::span<const int> bins,
                                       const ShortTermMemory& memory) const {
  Explanation e;
  e.state = key;
  e.visited = q_.Find(key) != nullptr;
  e.bins.assign(bins.begin(), bins.end());
  for (int i = 0; i < memory.length(); ++i) {
    if (memory.at(i) >= 0) e.memory.push_back(space_.actions().at(memory.at(i)));
  }
  const int n = q_.num_actions();
  e.q.resize(n);
  // Borrowed: a state that has learnt nothing, valued by its neighbours.
  const bool borrowed = RowOrInitial(key, e.q);
  e.probabilities.resize(n);
  ActionProbabilities(policy_, e.q, e.probabilities);
  const int best = ArgMax(e.q);
  e.greedy = space_.actions().at(best);
  e.rewards = reward_.EntriesFor(key);

  std::ostringstream t;
  t << "state " << key;
  if (borrowed) {
    t << " (nothing learnt: values borrowed from its neighbours along";
    for (int i : fill_) t << " " << space_.sensor(i).name;
    t << ")";
  } else {
    t << (e.visited ? " (visited)" : " (never visited: all values initial)");
  }
  t << "\n  sensors:";
  for (int i = 0; i < space_.num_sensors(); ++i) {
    t << " " << space_.sensor(i).name << "=bin " << bins[i];
  }
  t << "\n  memory (newest first):";
  if (e.memory.empty()) t << " empty";
  for (ActionId a : e.memory) t << " " << ActionName(a);
  t << "\n  would choose " << ActionName(e.greedy) << " (Q " << e.q[best] << ", p "
    << e.probabilities[best] << ")";
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return e.q[a] > e.q[b]; });
  t << "\n  top actions:";
  for (int i = 0; i < std::min(n, 3); ++i) {
    t << " " << ActionName(space_.actions().at(order[i])) << " Q=" << e.q[order[i]]
      << " p=" << e.probabilities[order[i]] << ";";
  }
  if (e.rewards.empty()) t << "\n  no reward entries involve this state";
  for (const RewardEntry& r : e.rewards) {
    t << "\n  reward entry #" << r.id << " " << RewardKindName(r.kind) << " worth "
      << r.reward;
    if (r.kind == RewardKind::kRemoteControl) {
      t << " (reached by " << r.remote_control << " command(s))";
    } else {
      t << " (" << r.positive << " praise, " << r.negative << " scolding"
        << (r.keyed_on_transition ? ", keyed on the transition" : "") << ")";
    }
  }
  e.text = t.str();
  return e;
}

StatusOr<Explanation> TdLearner::Explain() {
  if (!has_state_) {
    return FailedPreconditionError("no current state: episode " +
                                   std::to_string(episode_) +
                                   " has no observed sensor frame yet");
  }
  return MakeExplanation(current_, bins_, memory_);
}

StatusOr<Explanation> TdLearner::Explain(std::span<const double> raw,
                                         std::span<const ActionId> memory) {
  std::vector<int> bins;
  AIBO_ASSIGN_OR_RETURN(StateKey key, KeyFor(raw, memory, &bins));
  ShortTermMemory m(space_.memory_length());
  for (size_t i = memory.size(); i-- > 0;) m.Push(space_.actions().IndexOf(memory[i]));
  return MakeExplanation(key, bins, m);
}

StatusOr<Explanation> TdLearner::Explain(StateKey key) {
  std::vector<int> bins(space_.num_sensors());
  ShortTermMemory m(space_.memory_length());
  AIBO_RETURN_IF_ERROR(space_.Decode(key, bins, &m));
  return MakeExplanation(key, bins, m);
}

uint64_t TdLearner::Fingerprint() const {
  return q_.Fingerprint() * 31 + reward_.Fingerprint();
}

}  // namespace aibo::learning
