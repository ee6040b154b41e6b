#include "server/recorded_driver.h"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <mutex>

#include "server/learning/td_learner.h"
#include "storage/recorder.h"
#include "storage/sqlite_store.h"

namespace aibo::server {
namespace {

// The store's last error, shared with acknowledgement callbacks.
class StoreHealth {
 public:
  void Set(const Status& s) {
    std::lock_guard<std::mutex> lock(mu_);
    error_ = s.ToString();
  }
  std::string Get() const {
    std::lock_guard<std::mutex> lock(mu_);
    return error_.empty() ? "ok" : error_;
  }

 private:
  mutable std::mutex mu_;
  std::string error_;
};

class RecordedDriver final : public LearnerDriver {
 public:
  RecordedDriver(std::unique_ptr<storage::Store> store,
                 std::unique_ptr<storage::Recorder> recorder,
                 learning::LearnerConfig config)
      : store_(std::move(store)),
        recorder_(std::move(recorder)),
        config_(std::move(config)),
        health_(std::make_shared<StoreHealth>()) {}

  ~RecordedDriver() override {
    recorder_.reset();
    if (store_) (void)store_->Flush();
  }

  // The Recorder hands out a const learner; Explain/QValues for a given state
  // are non-const only because encoding counts clamped values, which is not
  // learning state and is not logged.
  learning::Learner& learner() override {
    return const_cast<learning::Learner&>(recorder_->learner());
  }
  StatusOr<learning::StepResult> Observe(std::span<const double> raw) override {
    return recorder_->Observe(raw, Ack());
  }
  Status ChooseInto(learning::Choice* choice) override {
    StatusOr<learning::Choice> c = recorder_->Choose(Ack());
    if (!c.ok()) return c.status();
    *choice = *c;
    return Status::Ok();
  }
  Status Act(learning::ActionId action, learning::ActionSource source) override {
    return recorder_->Act(action, source, Ack());
  }
  StatusOr<learning::FeedbackResult> Feedback(bool positive) override {
    return positive ? recorder_->Praise(Ack()) : recorder_->Scold(Ack());
  }
  void EndEpisode(learning::Outcome outcome) override {
    if (Status s = recorder_->EndEpisode(outcome, Ack()); !s.ok()) {
      spdlog::warn("end of episode not recorded: {}", s.ToString());
    }
  }
  void Interrupt() override {
    if (Status s = recorder_->Interrupt(Ack()); !s.ok()) {
      spdlog::warn("interrupt not recorded: {}", s.ToString());
    }
  }
  Status RemoveRewardEntry(uint64_t id) override {
    return recorder_->RemoveRewardEntry(id, Ack());
  }
  Status SetParams(const learning::LearnerConfig& next) override {
    // The log has no record for parameter changes, so a replay would learn with
    // the old ones. Only the policy's parameters are safe: replays use the
    // actions as recorded, not the probabilities.
    const learning::LearnerConfig& now = config_;
    const char* changed = nullptr;
    if (next.td.alpha != now.td.alpha) changed = "alpha";
    if (next.td.gamma != now.td.gamma) changed = "gamma";
    if (next.td.lambda != now.td.lambda) changed = "lambda";
    if (next.reward.remote_control_reward != now.reward.remote_control_reward)
      changed = "r_rc";
    if (changed != nullptr) {
      return FailedPreconditionError(
          std::string("params.") + changed +
          ": the experience log does not record parameter changes yet, so a live change "
          "would "
          "not survive recovery; set it in the config file and restart");
    }
    auto* td = dynamic_cast<learning::TdLearner*>(&learner());
    if (td == nullptr) {
      return FailedPreconditionError(
          "params: the baseline learner has no live parameters");
    }
    AIBO_RETURN_IF_ERROR(td->SetParams(next.td, next.policy, next.reward));
    config_ = next;
    return Status::Ok();
  }
  void SetMode(std::string_view mode) override { recorder_->set_mode(std::string(mode)); }

  StatusOr<uint64_t> Snapshot() override {
    auto done = std::make_shared<std::promise<Status>>();
    std::future<Status> written = done->get_future();
    recorder_->Snapshot([done](const Status& s) { done->set_value(s); });
    AIBO_RETURN_IF_ERROR(written.get());
    AIBO_ASSIGN_OR_RETURN(std::vector<storage::Snapshot> all, store_->ListSnapshots());
    uint64_t newest = 0;
    for (const auto& s : all) newest = std::max(newest, s.id);
    return newest;
  }
  Status Flush() override {
    Status s = store_->Flush();
    if (!s.ok()) health_->Set(s);
    return s;
  }
  std::string Health() const override { return health_->Get(); }

 private:
  storage::AckCallback Ack() {
    std::shared_ptr<StoreHealth> health = health_;
    return [health](const Status& s) {
      if (!s.ok()) health->Set(s);
    };
  }

  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<storage::Recorder> recorder_;
  learning::LearnerConfig config_;
  std::shared_ptr<StoreHealth> health_;
};

}  // namespace

StatusOr<std::unique_ptr<LearnerDriver>> OpenRecordedDriver(
    const RecordedDriverOptions& options, const learning::LearnerConfig& config,
    const learning::LearnerOptions& lo) {
  std::error_code ec;
  std::filesystem::create_directories(options.state_dir, ec);
  if (ec) {
    return UnavailableError("state_dir: cannot create '" + options.state_dir +
                            "': " + ec.message());
  }
  std::filesystem::permissions(options.state_dir, std::filesystem::perms::owner_all,
                               std::filesystem::perm_options::replace, ec);
  const std::string path = options.state_dir + "/aibod.db";
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<storage::Store> store,
                        storage::SqliteStore::Open(path, config));
  storage::RecorderOptions ro;
  ro.writer.snapshot_every = options.snapshot_every;
  ro.writer.clock = lo.clock;
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<storage::Recorder> recorder,
                        storage::Recorder::Create(store.get(), lo, ro));
  const storage::RecoveryStats& r = recorder->recovery();
  spdlog::info("store {}: recovered from {} (seq {}), {} records replayed{}", path,
               r.used_snapshot ? "a snapshot" : "the log alone", r.snapshot_seq,
               r.replayed, r.rederived ? ", re-derived under a changed config" : "");
  return std::unique_ptr<LearnerDriver>(
      new RecordedDriver(std::move(store), std::move(recorder), config));
}

}  // namespace aibo::server
