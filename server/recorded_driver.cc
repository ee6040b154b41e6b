#include "server/recorded_driver.h"

#include <spdlog/spdlog.h>

#include <atomic>
#include <filesystem>
#include <future>

#include "common/mutex.h"
#include "common/thread_annotations.h"
#include "storage/dream_episodes.h"
#include "storage/export.h"
#include "storage/judged_steps.h"
#include "storage/recorder.h"
#include "storage/sqlite_store.h"

namespace aibo::server {
namespace {

// The store's last error, shared with acknowledgement callbacks (which run on
// the store's writer thread), and whether the learner is ahead of the log.
class StoreHealth {
 public:
  // A commit failed: the learner holds what the log lost.
  void Failed(const Status& s) EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    error_ = s.ToString();
    has_error_.store(true);
    behind_.store(true);
  }
  // An error not from a commit (a flush, a rebuild): shown, nothing lost.
  void Set(const Status& s) EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    error_ = s.ToString();
    has_error_.store(true);
  }
  // A commit succeeded: the store works again.
  void Committed() EXCLUDES(mu_) {
    if (!has_error_.load()) return;
    MutexLock lock(&mu_);
    if (behind_.load()) return;  // a commit queued before the failure
    error_.clear();
    has_error_.store(false);
  }
  // True once after a failed commit: the caller must rebuild the learner.
  bool TakeBehind() { return behind_.exchange(false); }
  void SetBehind() { behind_.store(true); }
  std::string Get() const EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    return error_.empty() ? "ok" : error_;
  }

 private:
  mutable Mutex mu_;
  std::string error_ GUARDED_BY(mu_);
  std::atomic<bool> has_error_{false};
  std::atomic<bool> behind_{false};
};

// The stored episodes without deleted ones, as LearnerDriver::Episodes reads them.
StatusOr<std::vector<StoredEpisode>> StoredEpisodes(const storage::Store& store) {
  AIBO_ASSIGN_OR_RETURN(std::vector<storage::EpisodeInfo> all, store.Episodes());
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

class RecordedDriver final : public LearnerDriver {
 public:
  RecordedDriver(std::shared_ptr<storage::Store> store,
                 std::unique_ptr<storage::Recorder> recorder)
      : store_(std::move(store)),
        recorder_(std::move(recorder)),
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
    AIBO_RETURN_IF_ERROR(CatchUp());
    return recorder_->Observe(raw, Ack(std::move(done)));
  }
  Status ChooseInto(learning::Choice* choice, DriverAck done) override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    StatusOr<learning::Choice> c = recorder_->Choose(Ack(std::move(done)));
    if (!c.ok()) return c.status();
    *choice = *c;
    return Status::Ok();
  }
  Status Act(learning::ActionId action, learning::ActionSource source,
             DriverAck done) override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    return recorder_->Act(action, source, Ack(std::move(done)));
  }
  StatusOr<learning::FeedbackResult> Feedback(bool positive, DriverAck done) override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    return positive ? recorder_->Praise(Ack(std::move(done)))
                    : recorder_->Scold(Ack(std::move(done)));
  }
  StatusOr<learning::FeedbackResult> JudgeEnding(bool positive, DriverAck done) override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    return recorder_->JudgeEnding(positive, Ack(std::move(done)));
  }
  Status EndEpisode(learning::Outcome outcome, DriverAck done) override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    return recorder_->EndEpisode(outcome, Ack(std::move(done)));
  }
  Status Interrupt(DriverAck done) override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    return recorder_->Interrupt(Ack(std::move(done)));
  }
  Status RemoveRewardEntry(uint64_t id, DriverAck done) override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    return recorder_->RemoveRewardEntry(id, Ack(std::move(done)));
  }
  EpisodesFn Episodes() const override {
    std::shared_ptr<storage::Store> store = store_;
    return [store] { return StoredEpisodes(*store); };
  }
  Status DeleteEpisode(uint64_t id) override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    Status s = recorder_->DeleteEpisode(id);
    if (!s.ok()) {
      if (s.code() != StatusCode::kNotFound &&
          s.code() != StatusCode::kFailedPrecondition)
        health_->Set(s);
      return s;
    }
    // The re-derived learner has the live parameters the log recorded.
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
  JudgedStepsFn JudgedSteps() const override {
    std::shared_ptr<storage::Store> store = store_;
    return [store](learning::AmbiguityFinder* finder) -> StatusOr<JudgedStepCount> {
      AIBO_ASSIGN_OR_RETURN(storage::JudgedStepStats s,
                            storage::CollectJudgedSteps(*store, finder));
      return JudgedStepCount{s.judgements, s.skipped};
    };
  }
  Status SetParams(const learning::LiveParams& next, DriverAck done) override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    return recorder_->SetLiveParams(next, Ack(std::move(done)));
  }
  StatusOr<DreamSource> PrepareDream() override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    AIBO_RETURN_IF_ERROR(Flush());
    DreamSource source;
    source.upto_seq = store_->committed_seq();
    std::shared_ptr<storage::Store> store = store_;
    const uint64_t upto = source.upto_seq;
    source.load = [store, upto] { return storage::CollectDreamEpisodes(*store, upto); };
    return source;
  }
  Status InstallDream(learning::QTable table, const learning::DreamOptions& options,
                      uint64_t upto_seq, DriverAck done) override {
    AIBO_RETURN_IF_ERROR(CatchUp());
    AIBO_RETURN_IF_ERROR(recorder_->InstallDream(std::move(table), options, upto_seq,
                                                 Ack(std::move(done))));
    recorder_->Snapshot();
    return Status::Ok();
  }
  void SetMode(std::string_view mode) override { recorder_->set_mode(std::string(mode)); }

  StatusOr<uint64_t> Snapshot() override {
    AIBO_RETURN_IF_ERROR(CatchUp());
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
  // After a failed commit the learner is ahead of the log: rebuilds it from
  // what the log holds before anything else changes it.
  Status CatchUp() {
    if (!health_->TakeBehind()) return Status::Ok();
    Status s = recorder_->Resync();
    if (!s.ok()) {
      health_->Set(s);
      health_->SetBehind();
      return s.WithContext(
          "the learner is ahead of the store after a failed commit "
          "and could not be rebuilt from it");
    }
    spdlog::warn(
        "store: a commit failed ({}); the learner was rebuilt from the log "
        "({} records replayed)",
        health_->Get(), recorder_->recovery().replayed);
    return Status::Ok();
  }

  // Health first, so a client answered with the error sees it in Status.
  storage::AckCallback Ack(DriverAck done) {
    std::shared_ptr<StoreHealth> health = health_;
    return [health, done = std::move(done)](const Status& s) {
      if (s.ok()) {
        health->Committed();
      } else {
        health->Failed(s);
      }
      if (done) done(s);
    };
  }

  // Shared with exports running on other threads.
  std::shared_ptr<storage::Store> store_;
  std::unique_ptr<storage::Recorder> recorder_;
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
  storage::StoreOptions so;
  so.page_limit = options.max_pages;
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<storage::Store> store,
                        storage::SqliteStore::Open(path, config, so));
  storage::RecorderOptions ro;
  ro.recover.progress = options.recovery_progress;
  ro.writer.snapshot_every = options.snapshot_every;
  ro.writer.clock = lo.clock;
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<storage::Recorder> recorder,
                        storage::Recorder::Create(store.get(), lo, ro));
  const storage::RecoveryStats& r = recorder->recovery();
  spdlog::info("store {}: recovered from {} (seq {}), {} records replayed{}", path,
               r.used_snapshot ? "a snapshot" : "the log alone", r.snapshot_seq,
               r.replayed, r.rederived ? ", re-derived under a changed config" : "");
  return std::unique_ptr<LearnerDriver>(
      new RecordedDriver(std::move(store), std::move(recorder)));
}

}  // namespace aibo::server
