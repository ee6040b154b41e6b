#include "server/learner_driver.h"

namespace aibo::server {
namespace {

constexpr const char* kNoStore =
    "episodes are kept by the experience store, and this aibod has none (set "
    "state_dir in the config file)";

// Nothing to wait for: a change is as durable as it gets once made.
template <typename T>
T Acked(T result, const DriverAck& done) {
  if (result.ok() && done) done(Status::Ok());
  return result;
}

class UnrecordedDriver final : public LearnerDriver {
 public:
  explicit UnrecordedDriver(std::unique_ptr<learning::Learner> learner)
      : learner_(std::move(learner)) {}

  learning::Learner& learner() override { return *learner_; }
  StatusOr<learning::StepResult> Observe(std::span<const double> raw,
                                         DriverAck done) override {
    return Acked(learner_->Observe(raw), done);
  }
  Status ChooseInto(learning::Choice* choice, DriverAck done) override {
    return Acked(learner_->ChooseInto(choice), done);
  }
  Status Act(learning::ActionId action, learning::ActionSource source,
             DriverAck done) override {
    return Acked(learner_->Act(action, source), done);
  }
  StatusOr<learning::FeedbackResult> Feedback(bool positive, DriverAck done) override {
    return Acked(positive ? learner_->Praise() : learner_->Scold(), done);
  }
  StatusOr<learning::FeedbackResult> JudgeEnding(bool positive, DriverAck done) override {
    return Acked(learner_->JudgeEnding(positive), done);
  }
  Status EndEpisode(learning::Outcome outcome, DriverAck done) override {
    learner_->EndEpisode(outcome);
    return Acked(Status::Ok(), done);
  }
  Status Interrupt(DriverAck done) override {
    learner_->Interrupt();
    return Acked(Status::Ok(), done);
  }
  Status RemoveRewardEntry(uint64_t id, DriverAck done) override {
    return Acked(learner_->RemoveRewardEntry(id), done);
  }
  EpisodesFn Episodes() const override {
    return [] {
      return StatusOr<std::vector<StoredEpisode>>(FailedPreconditionError(kNoStore));
    };
  }
  Status DeleteEpisode(uint64_t id) override {
    return FailedPreconditionError("episode " + std::to_string(id) + ": " + kNoStore);
  }
  ExportFn Exporter() const override { return nullptr; }
  JudgedStepsFn JudgedSteps() const override { return nullptr; }
  Status SetParams(const learning::LiveParams& next, DriverAck done) override {
    return Acked(learner_->SetLiveParams(next), done);
  }
  StatusOr<DreamSource> PrepareDream() override {
    return FailedPreconditionError(
        "dreaming replays the stored episodes, and this aibod keeps no experience "
        "store (set state_dir in the config file)");
  }
  Status InstallDream(learning::QTable, const learning::DreamOptions&, uint64_t,
                      DriverAck) override {
    return FailedPreconditionError("dreaming needs an experience store");
  }
  void SetMode(std::string_view) override {}
  StatusOr<uint64_t> Snapshot() override {
    return FailedPreconditionError(
        "no experience store is configured (set state_dir in the config file)");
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
