// TdLearner: the thesis's learner - a sparse Q-table learnt online by Watkins
// Q(lambda) (Figure 7 with traces) or SARSA(lambda) (Figure 9), a softmax policy,
// a reward model learnt from the person, and instant learning.
//
// Watkins Q(lambda) cuts the traces when the action taken was not greedy in its
// state, whoever chose it (a person's override included). SARSA(lambda) needs
// the next action, so its update for a transition waits until that action is
// committed (or the episode ends). Instant learning replays a person-caused
// transition `instant_replays` times as one-step updates right after learning it.
// With RewardOptions::skip_revisited_finals the learner keeps the episode's path
// (its first state and every transition, as final-entry hashes; the first
// kMaxPath steps) and stores praise or scolding as a final entry only when the
// judged key is not on the path before the last step; otherwise the feedback
// still ends the episode and is learnt as the last transition's reward, and
// FeedbackResult::revisited says why no entry was recorded. With
// RewardOptions::count_passages the path also tells the reward model which
// final keys an episode went through before praise or scolding ended it.
// With LearnerConfig::feedback_delay (and a clock: LearnerOptions::clock;
// without one no delay is credited) the learner keeps the episode's last
// kMaxRecent steps with their arrival times (the clock's), and praise or
// scolding judges the step AssignDelayCredit picks, not necessarily the
// current one: its key gets the final entry (and the revisited and passage
// checks, against the path before it). When that step is the current one the
// final reward is learnt as without a delay; when it is earlier, the steps
// after it were the robot going on, so the pending update is applied as it
// would have been and the judged transition learns the final reward by one
// update towards it (and the instant replays), as a judged ending does. Every
// other credited step's transition moves towards the final reward by its
// share: Q += alpha * credit * (reward - Q). A step older than the kept ones
// gets no credit.
// With LearnerConfig::fill_unvisited a state that has learnt nothing is valued
// by its learnt neighbours along the named sensors, wherever the learner reads a
// state's values (choosing, Act's greediness, targets, QValues, Explain), and a
// row it creates starts from those values.
// When the Q-table cannot grow (memory, or LearnerOptions::max_table_bytes) the
// update that needed the row is skipped and the event's call returns
// RESOURCE_EXHAUSTED (Interrupt and EndEpisode, which return nothing, leave it
// to the next call); from then on every learning call returns it: the learner
// is behind its event stream and must be rebuilt from the log.
// See learner.h for the event contract. Not thread-safe.
#ifndef AIBO_LEARNING_TD_LEARNER_H_
#define AIBO_LEARNING_TD_LEARNER_H_

#include <vector>

#include "learning/learner.h"
#include "learning/learner_config.h"

namespace aibo::learning {

class TdLearner final : public Learner {
 public:
  static constexpr size_t kMaxPath = 65536;
  static constexpr size_t kMaxRecent = 64;

  // REQUIRES: config passed ValidateConfig; space built from it. Build it with
  // MakeLearner, which also refuses fill_unvisited over hashed keys.
  TdLearner(StateSpace space, const LearnerConfig& config, const LearnerOptions& options);

  const StateSpace& state_space() const override { return space_; }
  using Learner::Observe;
  StatusOr<StepResult> Observe(std::span<const double> raw) override;
  Status ChooseInto(Choice* choice) override;
  Status ProposeInto(Choice* choice) override;
  Status Act(ActionId action, ActionSource source) override;
  StatusOr<FeedbackResult> Praise() override { return Feedback(true); }
  StatusOr<FeedbackResult> Scold() override { return Feedback(false); }
  void EndEpisode(Outcome outcome = Outcome::kAborted) override;
  StatusOr<FeedbackResult> JudgeEnding(bool positive) override;
  std::optional<uint64_t> judgeable_ending() const override {
    return ending_.open ? std::optional<uint64_t>(ending_.episode) : std::nullopt;
  }
  void Interrupt() override;
  Status RemoveRewardEntry(uint64_t id) override;
  const RewardModel& reward_model() const override { return reward_; }
  StatusOr<std::vector<float>> QValues() const override;
  StatusOr<std::vector<float>> QValues(std::span<const double> raw,
                                       std::span<const ActionId> memory) override;
  StatusOr<Explanation> Explain() override;
  StatusOr<Explanation> Explain(std::span<const double> raw,
                                std::span<const ActionId> memory) override;
  StatusOr<Explanation> Explain(StateKey key) override;
  std::string SaveState() const override;
  std::function<std::string()> CaptureState() const override {
    // A copy's traces keep row pointers into this table, but SaveState reads
    // only their keys, actions and values.
    auto copy = std::make_shared<const TdLearner>(*this);
    return [copy] { return copy->SaveState(); };
  }
  Status LoadState(std::string_view bytes) override;
  uint64_t Fingerprint() const override;
  const QTable* q_table() const override { return &q_; }
  bool has_state() const override { return has_state_; }
  StateKey current_state() const override { return current_; }
  bool action_pending() const override { return pending_.active; }
  uint64_t episode() const override { return episode_; }
  uint32_t step() const override { return step_; }

  std::optional<LiveParams> live_params() const override;
  Status SetLiveParams(const LiveParams& params) override;
  Status CopyDreamInputs(std::unique_ptr<DreamInputs>* out) const override;
  // Installs a Q-table learnt elsewhere (a dream's result) in place of the
  // current one; everything else (reward model, episode, traces, memory, RNG)
  // stays. Traces keep their keys and find their rows in the new table on next
  // use. Reward-state marks are re-derived from the reward model.
  // INVALID_ARGUMENT, with the learner unchanged, when the action count differs.
  Status ReplaceTable(QTable table) override;

  const EligibilityTraces& traces() const { return traces_; }
  const TdParams& params() const { return params_; }
  // Parameter changes beyond LiveParams (the algorithm, trace options); the
  // state space, action set, final_key and rc_key cannot change on a live
  // learner.
  Status SetParams(const TdParams& td, const PolicyParams& policy,
                   const RewardOptions& reward);

 private:
  struct Pending {  // an action committed and not yet observed
    bool active = false;
    int action = 0;
    ActionSource source = ActionSource::kPolicy;
    bool greedy = true;
    StateKey from = 0;
    ShortTermMemory memory_before;
  };
  struct Last {  // the transition that led to the current state
    bool valid = false;
    StateKey previous = 0;
    int action = 0;
    ActionSource source = ActionSource::kPolicy;
    double target = 0;     // the target its update used (for corrections)
    bool applied = false;  // false while a SARSA update waits for the next action
    double reward = 0;
    float decay = 0;  // trace decay its (deferred) update applies
  };

  struct Recent {              // a step of the episode, kept for a delayed judgement
    TransitionKey key;         // as Feedback would judge it then
    int64_t arrived = 0;       // the clock when it was observed
    uint64_t path_before = 0;  // path_ entries before this step's own
  };

  struct Ending {  // the last episode the robot ended itself (JudgeEnding)
    bool open = false;
    uint64_t episode = 0;
    TransitionKey key;  // the transition it ended at (has_previous always)
  };

  StatusOr<FeedbackResult> Feedback(bool positive);
  // Feedback's learning when the judged step is `judged`, before the current
  // one, and the other credited steps' shares (feedback_delay).
  Status LearnDelayedFinal(const TransitionKey& judged, const Reward& reward,
                           FeedbackResult* result);
  Status SpreadCredit(const DelayCredit& credit, double reward);
  // Keeps a step for a delayed judgement (feedback_delay on), the oldest
  // dropped past kMaxRecent.
  void NoteRecent(const TransitionKey& key, int64_t arrived, uint64_t path_before);
  // The reward of the pending step's arrival at `next` (next_row: its row, or
  // null), with a person's command judged as RewardOptions says.
  Reward StepReward(const Pending& p, StateKey next, const float* next_row) const;
  // This learner's parameters with `p` applied, validated (nothing changes).
  Status WithLive(const LiveParams& p, TdParams* td, PolicyParams* policy,
                  RewardOptions* reward) const;
  Status CheckCanAct() const;
  void NotePath(const TransitionKey& t);
  // True when the key judged now was reached earlier in this episode: among
  // the first `before` steps of the path.
  bool Revisited(const TransitionKey& t, size_t before) const;
  // The path entries before the current step's own (the whole path when the
  // current key is not its last entry: frames without an action came since).
  size_t PathBeforeCurrent(const TransitionKey& t) const;
  void Commit(int index, ActionSource source, bool greedy);
  // The bits of a row's marks word (QTable::Marks), derived from the reward
  // model: the state has reward entries; a person commanded from it.
  static constexpr uint32_t kRewardMark = 1;
  static constexpr uint32_t kTaughtMark = 2;
  // Sets every row's marks from `reward` (creating the rows it names).
  static Status MarkFromRewards(const RewardModel& reward, QTable* q);
  // Sets `bit` in the marks of `state`'s row, creating the row.
  void Mark(StateKey state, uint32_t bit);
  void MarkRewardState(StateKey state) { Mark(state, kRewardMark); }
  // With untried_below_taught: lowers the untried actions in `values`, the
  // values read for a state a person commanded from (see LearnerConfig).
  void RankUntriedBelowTaught(std::span<float> values) const;
  // The largest value RankUntriedBelowTaught leaves in `row`, without a copy.
  double TaughtMax(const float* row) const;
  bool Taught(const float* row) const {
    return untried_below_taught_ && row != nullptr && (QTable::Marks(row) & kTaughtMark);
  }
  double MaxQ(StateKey s) const;
  double QAt(StateKey s, int action) const;
  // True when the row exists and holds a value other than the initial one.
  bool Learnt(const float* row) const;
  // The mean of the learnt rows one bin away along a fill_unvisited sensor, and
  // true; or the initial value and false when none has learnt anything.
  bool FillFromNeighbours(StateKey s, std::span<float> out) const;
  // The row an update of s writes to, created when s has none. With
  // fill_unvisited, a row that has learnt nothing first takes its neighbours'
  // values.
  float* RowToLearn(StateKey s);
  // One TD update of (s, a) towards target through the traces.
  double Update(StateKey s, int action, double target, float decay);
  // Instant learning: one-step replays of (s, a) towards reward, plus the
  // discounted value of next unless the step was terminal.
  void Replay(StateKey s, int action, const Reward& reward, bool terminal, StateKey next);
  // The values the learner reads for s: its row, its neighbours' (fill_unvisited,
  // when s has learnt nothing; then true), or the initial value.
  bool RowOrInitial(StateKey s, std::span<float> out) const;
  StatusOr<StateKey> KeyFor(std::span<const double> raw, std::span<const ActionId> memory,
                            std::vector<int>* bins);
  Explanation MakeExplanation(StateKey key, std::span<const int> bins,
                              const ShortTermMemory& memory) const;
  int64_t Now() const { return clock_ ? clock_->NowMicros() : 0; }

  StateSpace space_;
  bool untried_below_taught_ = false;
  TdParams params_;
  PolicyParams policy_;
  RewardModel reward_;
  QTable q_;
  EligibilityTraces traces_;
  Rng rng_;
  const Clock* clock_;

  uint64_t episode_ = 1;
  uint32_t step_ = 0;
  bool has_state_ = false;
  StateKey current_ = 0;
  std::vector<int> bins_;
  ShortTermMemory memory_;
  Pending pending_;
  Last last_;
  // The episode's steps so far as final-entry hashes (FinalKeyHash): its first
  // state, then every transition. Kept only with skip_revisited_finals.
  std::vector<uint64_t> path_;
  Ending ending_;
  FeedbackDelay delay_;
  std::vector<Recent> recent_;  // kept only with delay_ on
  std::vector<int> fill_;       // sensor indices of LearnerConfig::fill_unvisited
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_TD_LEARNER_H_
