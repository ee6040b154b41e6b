// Learner: the one interface the daemon drives (and storage replays).
//
// A learner turns a stream of events - sensor frames, actions taken (by the
// policy or a person), praise, scolding, episode ends, reward-entry removals -
// into a policy. Everything it learns is a deterministic function of that event
// stream: randomness is used only to *propose* an action (Choose), and the
// choice is committed through the same Act() a replay of the log uses. So
// feeding a fresh learner the logged events reproduces its tables bit for bit.
//
// Typical step: Choose() (or Command(a) by a person) -> the robot acts ->
// Observe(frame) learns the transition -> Choose() ...
// Praise()/Scold() end the episode as success/failure; a final state reached on
// its own ends it too (StepResult::episode_ended).
//
// Not thread-safe: the daemon's brain strand owns a learner.
#ifndef AIBO_LEARNING_LEARNER_H_
#define AIBO_LEARNING_LEARNER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "common/status.h"
#include "learning/actions.h"
#include "learning/clock.h"
#include "learning/eligibility_traces.h"
#include "learning/policy.h"
#include "learning/q_table.h"
#include "learning/reward_model.h"
#include "learning/rng.h"
#include "learning/state_space.h"

namespace aibo::learning {

struct TdParams;
struct DreamInputs;  // dreamer.h

// The parameters a live learner may change (Control.SetParams): they change how
// it learns from now on, not what it has learnt, so a log replay applies them at
// the position they were changed.
struct LiveParams {
  double alpha = 0.3;                  // learning rate, (0, 1]
  double gamma = 0.95;                 // discount, [0, 1]
  double lambda = 0.9;                 // trace decay, [0, 1]
  double beta = 50.0;                  // softmax sharpness, >= 0
  double epsilon = 0.1;                // epsilon-greedy exploration, [0, 1]
  double remote_control_reward = 0.2;  // r_rc
  bool operator==(const LiveParams&) const = default;
};

// Who chose an action. kReplay marks instant-learning replays in the log.
enum class ActionSource : uint8_t { kPolicy = 0, kPerson = 1, kReplay = 2 };
std::string_view ActionSourceName(ActionSource source);

enum class Outcome : uint8_t { kNone = 0, kSuccess = 1, kFailure = 2, kAborted = 3 };
std::string_view OutcomeName(Outcome outcome);

struct Choice {
  ActionId action = ActionId::kDoNothing;
  int index = 0;                     // column in the action set
  std::vector<float> probabilities;  // per enabled action, as chosen with
  bool greedy = false;
};

// What one observed frame did.
struct StepResult {
  bool transition = false;  // false: the frame only set the episode's start state
  uint64_t episode = 0;
  uint32_t step = 0;  // transitions so far in this episode
  StateKey previous = 0;
  StateKey state = 0;
  ActionId action = ActionId::kDoNothing;
  ActionSource source = ActionSource::kPolicy;
  Reward reward;
  double td_error = 0.0;
  size_t live_traces = 0;
  bool episode_ended = false;
  Outcome outcome = Outcome::kNone;
  int64_t time_micros = 0;
};

// What praise or scolding did.
struct FeedbackResult {
  uint64_t episode = 0;
  StateKey state = 0;  // the state judged
  // How many steps before the current one the judged step is (0 unless the
  // learner credits a person's delay: LearnerConfig::feedback_delay).
  uint32_t steps_back = 0;
  int64_t time_micros = 0;    // the learner's clock when it was given
  uint64_t reward_entry = 0;  // id of the final entry recorded (0: none)
  // No entry was recorded: the judged state (or transition) had been reached
  // earlier in the episode (RewardOptions::skip_revisited_finals).
  bool revisited = false;
  Reward reward;                   // the model's verdict after recording
  bool learnt_transition = false;  // false when no action preceded in this episode
  double td_error = 0.0;
};

struct Explanation {
  StateKey state = 0;
  bool visited = false;
  std::vector<int> bins;             // discretized sensors
  std::vector<ActionId> memory;      // newest first; empty slots omitted
  std::vector<float> q;              // per enabled action
  std::vector<float> probabilities;  // per enabled action
  ActionId greedy = ActionId::kDoNothing;
  std::vector<RewardEntry> rewards;  // entries that involve this state
  std::string text;                  // for a person to read
};

class Learner {
 public:
  virtual ~Learner() = default;

  virtual const StateSpace& state_space() const = 0;
  const ActionSet& actions() const { return state_space().actions(); }

  // Learns the transition completed by this frame (if an action was taken) and
  // moves to its state. INVALID_ARGUMENT names a missing/NaN sensor; nothing
  // changes then.
  virtual StatusOr<StepResult> Observe(std::span<const double> raw) = 0;
  StatusOr<StepResult> Observe(const SensorFrame& frame);

  // Samples the policy in the current state and commits the action.
  // FAILED_PRECONDITION before the episode's first frame or while an action runs.
  StatusOr<Choice> Choose();
  // Choose into a caller-owned Choice (reuses its buffer; the hot path).
  virtual Status ChooseInto(Choice* choice) = 0;
  // The probabilities in the current state, and a sample, without committing.
  virtual Status ProposeInto(Choice* choice) = 0;
  // A person's command: commits `action`; the state it leads to becomes a
  // remote-control reward state and the transition is replayed at once.
  // INVALID_ARGUMENT when the action is not enabled.
  Status Command(ActionId action) { return Act(action, ActionSource::kPerson); }
  // Commits an action (what Choose and Command do; what a log replay calls).
  virtual Status Act(ActionId action, ActionSource source) = 0;

  // Records the current state as a positive / negative final state, learns the
  // transition that led to it as final, and ends the episode.
  // FAILED_PRECONDITION when no state has been observed in this episode.
  virtual StatusOr<FeedbackResult> Praise() = 0;
  virtual StatusOr<FeedbackResult> Scold() = 0;
  // Ends the episode without feedback (traces and memory cleared).
  virtual void EndEpisode(Outcome outcome = Outcome::kAborted) = 0;

  // Feedback on an ending the robot reached itself. When a step reaches a final
  // entry, the episode ends at once and the next one begins, before a person
  // who saw it can react. The last episode that ended so (StepResult::
  // episode_ended) stays open to one judgement until a later episode ends,
  // whatever is happening in the episode now running:
  // JudgeEnding records the praise (positive) or scolding as evidence for the
  // transition the episode ended at - the same entry Praise()/Scold() would
  // have recorded there - and moves that transition's value towards the
  // entry's new reward, without traces; the current episode, its memory and
  // traces are untouched. The result's `episode` is the judged one.
  // FAILED_PRECONDITION when no such ending is open (none, already judged, or
  // a later episode has ended); nothing changes then.
  virtual StatusOr<FeedbackResult> JudgeEnding(bool positive) = 0;
  // The learner's number of the episode JudgeEnding would judge, if any.
  virtual std::optional<uint64_t> judgeable_ending() const = 0;
  // The robot was lost: the action in flight is forgotten so that no transition
  // is learnt across the gap; the episode continues from the next frame.
  virtual void Interrupt() = 0;

  // Removes a reward entry (a wrong final state, as the thesis deleted by hand).
  virtual Status RemoveRewardEntry(uint64_t id) = 0;
  virtual const RewardModel& reward_model() const = 0;

  // Q-values for the current state, or for a state given as raw values + memory
  // (newest action first).
  virtual StatusOr<std::vector<float>> QValues() const = 0;
  virtual StatusOr<std::vector<float>> QValues(std::span<const double> raw,
                                               std::span<const ActionId> memory) = 0;
  virtual StatusOr<Explanation> Explain() = 0;
  virtual StatusOr<Explanation> Explain(std::span<const double> raw,
                                        std::span<const ActionId> memory) = 0;
  // The same for a state given by its key (as reward entries, episodes and
  // events name it). INVALID_ARGUMENT naming the key when it is no state of
  // this state space; FAILED_PRECONDITION when the keys are hashed.
  virtual StatusOr<Explanation> Explain(StateKey key) = 0;

  // The whole learning state (table, reward model, episode, traces, memory,
  // RNG) as bytes, and back. LoadState refuses bytes of another shape with
  // INVALID_ARGUMENT / DATA_LOSS and leaves the learner unchanged.
  virtual std::string SaveState() const = 0;
  // A copy of the learning state taken now, serialized later: the returned
  // function produces exactly what SaveState() returns at this moment. The copy
  // is rows and counters only, so the owner pauses for a memory copy while the
  // serialization runs wherever the function is called (a writer thread).
  virtual std::function<std::string()> CaptureState() const = 0;
  virtual Status LoadState(std::string_view bytes) = 0;
  // Order-independent hash of the Q-table and reward model: equal for learners
  // that learnt the same values bit for bit.
  virtual uint64_t Fingerprint() const = 0;
  // The Q-table, or null for learners without one.
  virtual const QTable* q_table() const = 0;

  // Live parameters. Learners without them (the preference baseline) answer
  // nullopt / FAILED_PRECONDITION. SetLiveParams validates every field
  // (INVALID_ARGUMENT naming it) and changes nothing on an error.
  virtual std::optional<LiveParams> live_params() const = 0;
  virtual Status SetLiveParams(const LiveParams& params) = 0;

  // Dreaming (dreamer.h). CopyDreamInputs copies what a dream starts from (the
  // state space, reward model, parameters and Q-table) so the dream can run on
  // another thread while this learner keeps serving; ReplaceTable installs the
  // dream's table (everything else stays). Learners without a Q-table answer
  // FAILED_PRECONDITION.
  virtual Status CopyDreamInputs(std::unique_ptr<DreamInputs>* out) const = 0;
  virtual Status ReplaceTable(QTable table) = 0;

  virtual bool has_state() const = 0;
  virtual StateKey current_state() const = 0;
  virtual bool action_pending() const = 0;
  virtual uint64_t episode() const = 0;
  virtual uint32_t step() const = 0;
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_LEARNER_H_
