#include "server/recorded_driver.h"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <future>
#include <mutex>

#include "server/learning/td_learner.h"
#include "storage/export.h"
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
  RecordedDriver(std::shared_ptr<storage::Store> store,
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
  StatusOr<learning::StepResult> Observe(std::span<const double> raw,
                                         DriverAck done) override {
    return recorder_->Observe(raw, Ack(std::move(done)));
  }
  Status ChooseInto(learning::Choice* choice, DriverAck done) override {
    StatusOr<learning::Choice> c = recorder_->Choose(Ack(std::move(done)));
    if (!c.ok()) return c.status();
    *choice = *c;
    return Status::Ok();
  }
  Status Act(learning::ActionId action, learning::ActionSource source,
             DriverAck done) override {
    return recorder_->Act(action, source, Ack(std::move(done)));
  }
  StatusOr<learning::FeedbackResult> Feedback(bool positive, DriverAck done) override {
    return positive ? recorder_->Praise(Ack(std::move(done)))
                    : recorder_->Scold(Ack(std::move(done)));
  }
  Status EndEpisode(learning::Outcome outcome, DriverAck done) override {
    return recorder_->EndEpisode(outcome, Ack(std::move(done)));
  }
  Status Interrupt(DriverAck done) override {
    return recorder_->Interrupt(Ack(std::move(done)));
  }
  Status RemoveRewardEntry(uint64_t id, DriverAck done) override {
    return recorder_->RemoveRewardEntry(id, Ack(std::move(done)));
  }
  StatusOr<std::vector<StoredEpisode>> Episodes() const override {
    AIBO_ASSIGN_OR_RETURN(std::vector<storage::EpisodeInfo> all, store_->Episodes());
    std::vector<StoredEpisode> out;
    for (const storage::EpisodeInfo& e : all) {
      if (e.deleted) continue;
      StoredEpisode s;
      s.id = e.id;
      s.transitions = e.transitions;
      s.outcome = e.outcome;
      s.finished = e.finished;
      s.mode = e.mode;
      s.start_micros = e.start_micros;
      s.end_micros = e.end_micros;
      out.push_back(std::move(s));
    }
    return out;
  }
  Status DeleteEpisode(uint64_t id) override {
    Status s = recorder_->DeleteEpisode(id);
    if (!s.ok()) {
      if (s.code() != StatusCode::kNotFound &&
          s.code() != StatusCode::kFailedPrecondition)
        health_->Set(s);
      return s;
    }
    // The re-derived learner starts from the store's config; keep the live
    // policy parameters (the only ones a stored learner may change live).
    if (auto* td = dynamic_cast<learning::TdLearner*>(&learner()); td != nullptr) {
      AIBO_RETURN_IF_ERROR(td->SetParams(config_.td, config_.policy, config_.reward));
    }
    return Status::Ok();
  }
  ExportFn Exporter() const override {
    std::shared_ptr<storage::Store> store = store_;
    return [store](std::string_view format, std::ostream* out) -> Status {
      if (format == "jsonl") return storage::ExportJsonl(*store, out);
      if (format == "csv") return storage::ExportTransitionsCsv(*store, out);
      if (format == "episodes_csv") return storage::ExportEpisodesCsv(*store, out);
      return InvalidArgumentError("format: '" + std::string(format) +
                                  "' is not one of jsonl, csv, episodes_csv");
    };
  }
  Status SetParams(const learning::LearnerConfig& next) override {
    // The log records learner events, not parameter changes: a replay (after a
    // crash, a restart or an episode deletion) runs under the store's
    // configuration. Only the policy's parameters are safe to change live:
    // replays use the actions as recorded, not the probabilities.
    const learning::LearnerConfig& now = config_;
    std::string changed;
    auto note = [&changed](bool differs, const char* name) {
      if (differs) changed += (changed.empty() ? "" : ", ") + std::string(name);
    };
    note(next.td.alpha != now.td.alpha, "learner.alpha");
    note(next.td.gamma != now.td.gamma, "learner.gamma");
    note(next.td.lambda != now.td.lambda, "learner.lambda");
    note(next.reward.remote_control_reward != now.reward.remote_control_reward,
         "learner.r_rc");
    if (!changed.empty()) {
      return FailedPreconditionError(
          "params: " + changed +
          " cannot change live with an experience store: the log records learner "
          "events, not parameter changes, so recovery after a restart or crash would "
          "replay it with the old value and silently undo the change. Set " +
          changed +
          " in the config file and restart aibod: the store sees the new "
          "configuration and re-derives the Q-table from the whole log under it");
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
  // Health first, so a client answered with the error sees it in Status.
  storage::AckCallback Ack(DriverAck done) {
    std::shared_ptr<StoreHealth> health = health_;
    return [health, done = std::move(done)](const Status& s) {
      if (!s.ok()) health->Set(s);
      if (done) done(s);
    };
  }

  // Shared with exports running on other threads.
  std::shared_ptr<storage::Store> store_;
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
