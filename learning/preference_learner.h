// PreferenceLearner: the baseline. A context-free weight per action, raised
// when the last action is praised and lowered when it is scolded, sampled by
// softmax - what the thesis (section 1.3.1) observed AIBO Explorer doing. It has
// no state, no memory and no reward model, so it cannot learn sequences; it is
// here so experiments can show that side by side. Same event contract as every
// Learner. Not thread-safe.
#ifndef AIBO_LEARNING_PREFERENCE_LEARNER_H_
#define AIBO_LEARNING_PREFERENCE_LEARNER_H_

#include <vector>

#include "learning/learner.h"
#include "learning/learner_config.h"

namespace aibo::learning {

class PreferenceLearner final : public Learner {
 public:
  PreferenceLearner(StateSpace space, const LearnerConfig& config,
                    const LearnerOptions& options);

  const StateSpace& state_space() const override { return space_; }
  using Learner::Observe;
  StatusOr<StepResult> Observe(std::span<const double> raw) override;
  Status ChooseInto(Choice* choice) override;
  Status ProposeInto(Choice* choice) override;
  Status Act(ActionId action, ActionSource source) override;
  StatusOr<FeedbackResult> Praise() override { return Feedback(true); }
  StatusOr<FeedbackResult> Scold() override { return Feedback(false); }
  void EndEpisode(Outcome outcome = Outcome::kAborted) override;
  // The baseline keeps no final states, so the robot never ends an episode itself.
  StatusOr<FeedbackResult> JudgeEnding(bool) override {
    return FailedPreconditionError(
        "the preference baseline never ends an episode itself; there is no ending "
        "to judge");
  }
  std::optional<uint64_t> judgeable_ending() const override { return std::nullopt; }
  void Interrupt() override { pending_ = false; }
  Status RemoveRewardEntry(uint64_t id) override { return reward_.Remove(id); }
  const RewardModel& reward_model() const override { return reward_; }
  StatusOr<std::vector<float>> QValues() const override { return weights_; }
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
    auto copy = std::make_shared<const PreferenceLearner>(*this);
    return [copy] { return copy->SaveState(); };
  }
  Status LoadState(std::string_view bytes) override;
  uint64_t Fingerprint() const override;
  const QTable* q_table() const override { return nullptr; }
  std::optional<LiveParams> live_params() const override { return std::nullopt; }
  Status SetLiveParams(const LiveParams&) override {
    return FailedPreconditionError(
        "params: the preference baseline has no alpha, gamma, lambda, beta or r_rc");
  }
  Status CopyDreamInputs(std::unique_ptr<DreamInputs>*) const override {
    return FailedPreconditionError(
        "dreaming: the preference baseline has no Q-table to dream over");
  }
  Status ReplaceTable(QTable) override {
    return FailedPreconditionError("the preference baseline has no Q-table");
  }
  bool has_state() const override { return has_state_; }
  StateKey current_state() const override { return current_; }
  bool action_pending() const override { return pending_; }
  uint64_t episode() const override { return episode_; }
  uint32_t step() const override { return step_; }

  const std::vector<float>& weights() const { return weights_; }

 private:
  StatusOr<FeedbackResult> Feedback(bool positive);
  Explanation MakeExplanation() const;

  StateSpace space_;
  PolicyParams policy_;
  PreferenceParams params_;
  RewardModel reward_;  // stays empty: the baseline keeps no reward states
  Rng rng_;
  const Clock* clock_;
  std::vector<float> weights_;
  uint64_t episode_ = 1;
  uint32_t step_ = 0;
  bool has_state_ = false;
  StateKey current_ = 0;
  bool pending_ = false;
  int pending_action_ = 0;
  ActionSource pending_source_ = ActionSource::kPolicy;
  int last_action_ = -1;  // the action praise or scolding applies to
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_PREFERENCE_LEARNER_H_
