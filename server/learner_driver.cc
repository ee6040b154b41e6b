#include "server/learner_driver.h"

#include "server/learning/td_learner.h"

namespace aibo::server {
namespace {

class UnrecordedDriver final : public LearnerDriver {
 public:
  explicit UnrecordedDriver(std::unique_ptr<learning::Learner> learner)
      : learner_(std::move(learner)) {}

  learning::Learner& learner() override { return *learner_; }
  StatusOr<learning::StepResult> Observe(std::span<const double> raw) override {
    return learner_->Observe(raw);
  }
  Status ChooseInto(learning::Choice* choice) override {
    return learner_->ChooseInto(choice);
  }
  Status Act(learning::ActionId action, learning::ActionSource source) override {
    return learner_->Act(action, source);
  }
  StatusOr<learning::FeedbackResult> Feedback(bool positive) override {
    return positive ? learner_->Praise() : learner_->Scold();
  }
  void EndEpisode(learning::Outcome outcome) override { learner_->EndEpisode(outcome); }
  void Interrupt() override { learner_->Interrupt(); }
  Status RemoveRewardEntry(uint64_t id) override {
    return learner_->RemoveRewardEntry(id);
  }
  Status SetParams(const learning::LearnerConfig& next) override {
    auto* td = dynamic_cast<learning::TdLearner*>(learner_.get());
    if (td == nullptr) {
      return FailedPreconditionError(
          "params: the baseline learner has no live parameters");
    }
    return td->SetParams(next.td, next.policy, next.reward);
  }
  void SetMode(std::string_view) override {}
  StatusOr<uint64_t> Snapshot() override {
    return FailedPreconditionError("no experience store is configured");
  }
  Status Flush() override { return Status::Ok(); }
  std::string Health() const override { return "none"; }

 private:
  std::unique_ptr<learning::Learner> learner_;
};

}  // namespace

StatusOr<std::unique_ptr<LearnerDriver>> MakeUnrecordedDriver(
    const learning::LearnerConfig& config, const learning::LearnerOptions& options) {
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<learning::Learner> learner,
                        learning::MakeLearner(config, options));
  return std::unique_ptr<LearnerDriver>(new UnrecordedDriver(std::move(learner)));
}

}  // namespace aibo::server
