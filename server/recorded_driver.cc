#include "server/recorded_driver.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <future>

#include "common/mutex.h"
#include "common/quote.h"
#include "common/rate_limiter.h"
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
    last_ = s;
    has_error_.store(true);
    behind_.store(true);
  }
  // An error not from a commit (a flush, a rebuild): shown, nothing lost.
  void Set(const Status& s) EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    error_ = s.ToString();
    last_ = s;
    has_error_.store(true);
  }
  // A commit succeeded: the store works again.
  void Committed() EXCLUDES(mu_) {
    if (!has_error_.load()) return;
    MutexLock lock(&mu_);
    if (behind_.load()) return;  // a commit queued before the failure
    error_.clear();
    last_ = Status::Ok();
    has_error_.store(false);
  }
  // True once after a failed commit: the caller must rebuild the learner.
  bool TakeBehind() { return behind_.exchange(false); }
  void SetBehind() { behind_.store(true); }
  bool has_error() const { return has_error_.load(); }
  // The error shown (OK when none).
  Status last() const EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    return last_;
  }
  // Shown while there is no error: "read_only: <why>", or what a salvaging
  // recovery skipped. Set once, before any acknowledgement runs.
  void SetStanding(std::string standing) EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    standing_ = std::move(standing);
  }
  std::string Get() const EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    if (!error_.empty()) return error_;
    return standing_.empty() ? "ok" : standing_;
  }

 private:
  mutable Mutex mu_;
  std::string error_ GUARDED_BY(mu_);
  Status last_ GUARDED_BY(mu_);
  std::string standing_ GUARDED_BY(mu_);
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
                 std::unique_ptr<storage::Recorder> recorder,
                 const RecordedDriverOptions& options)
      : store_(std::move(store)),
        recorder_(std::move(recorder)),
        health_(std::make_shared<StoreHealth>()),
        options_(options) {
    const storage::RecoveryStats& r = recorder_->recovery();
    if (!store_->read_only_reason().empty()) {
      health_->SetStanding("read_only: " + store_->read_only_reason());
    } else if (r.salvaged > 0) {
      health_->SetStanding("ok, salvaged: " + std::to_string(r.salvaged) +
                           " damaged log records skipped (first: " + r.first_salvaged +
                           ")");
    }
    if (options_.metrics != nullptr) {
      options_.metrics->store_salvaged_records.store(r.salvaged);
      options_.metrics->store_read_only.store(store_->read_only_reason().empty() ? 0 : 1);
    }
  }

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
      return InvalidArgumentError("format: '" + QuoteForError(format) +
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
  // what the log holds before anything else changes it, then leaves the store
  // alone for the back-off (see recorded_driver.h). A read-only store refuses.
  Status CatchUp() {
    if (!store_->read_only_reason().empty()) {
      return FailedPreconditionError(store_->read_only_reason() +
                                     ": nothing can be learnt until it can be "
                                     "written (make it writable and restart aibod)");
    }
    const auto now = std::chrono::steady_clock::now();
    if (health_->TakeBehind()) {
      // The learner goes back to what the log holds at once; only the store is
      // left alone until retry_at_.
      backoff_ = backoff_.count() == 0
                     ? options_.commit_backoff_initial
                     : std::min(backoff_ * 2, options_.commit_backoff_max);
      retry_at_ = now + backoff_;
      if (options_.metrics != nullptr) options_.metrics->store_rebuilds.fetch_add(1);
      Status s = recorder_->Resync();
      const RateLimiter::Verdict told = warnings_.Take(now);
      if (told.suppressed > 0) {
        spdlog::warn("store: {} similar warnings suppressed", told.suppressed);
      }
      if (!s.ok()) {
        health_->Set(s);
        health_->SetBehind();
        return s.WithContext(
            "the learner is ahead of the store after a failed commit "
            "and could not be rebuilt from it");
      }
      if (told.log) {
        spdlog::warn(
            "store: a commit failed ({}); the learner was rebuilt from the log "
            "({} records replayed); the store is tried again in {} ms",
            health_->Get(), recorder_->recovery().replayed, backoff_.count());
      }
    } else if (!health_->has_error()) {  // a commit succeeded since: no back-off
      backoff_ = std::chrono::milliseconds(0);
      retry_at_ = {};
    }
    if (now < retry_at_) {
      const Status last = health_->last();
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(retry_at_ - now);
      return Status(
          last.ok() ? StatusCode::kUnavailable : last.code(),
          "store: " + (last.ok() ? std::string("a commit failed") : last.message()) +
              "; the store is tried again in " + std::to_string(left.count()) + " ms");
    }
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
  const RecordedDriverOptions options_;
  // The back-off after a failed commit (the strand's, as every call).
  std::chrono::milliseconds backoff_{0};
  std::chrono::steady_clock::time_point retry_at_;
  // Five warnings about failed commits per minute, then a count.
  RateLimiter warnings_{5, std::chrono::minutes(1)};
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
  ro.recover.salvage = options.salvage;
  ro.writer.snapshot_every = options.snapshot_every;
  ro.writer.clock = lo.clock;
  StatusOr<std::unique_ptr<storage::Recorder>> made =
      storage::Recorder::Create(store.get(), lo, ro);
  if (!made.ok() && made.status().code() == StatusCode::kDataLoss) {
    return DataLossError(made.status().message() +
                         "; start aibod with --salvage to skip damaged records (they "
                         "stay in the log) and count them in store_health");
  }
  if (!made.ok()) return made.status();
  std::unique_ptr<storage::Recorder> recorder = std::move(*made);
  const storage::RecoveryStats& r = recorder->recovery();
  spdlog::info("store {}: recovered from {} (seq {}), {} records replayed{}", path,
               r.used_snapshot ? "a snapshot" : "the log alone", r.snapshot_seq,
               r.replayed, r.rederived ? ", re-derived under a changed config" : "");
  if (r.salvaged > 0) {
    spdlog::warn("store {}: --salvage skipped {} damaged log records (first: {})", path,
                 r.salvaged, r.first_salvaged);
  }
  if (!store->read_only_reason().empty()) {
    spdlog::warn("{}: serving what it holds; nothing new is learnt",
                 store->read_only_reason());
  }
  return std::unique_ptr<LearnerDriver>(
      new RecordedDriver(std::move(store), std::move(recorder), options));
}

}  // namespace aibo::server
