// Recovery and the Recorder: how the daemon keeps a learner and its log in step.
//
// Recover() brings a fresh learner to the state the log implies: the newest
// snapshot taken under the store's configuration (and after the last episode
// deletion), then the records after it, replayed through the same learner code.
// With no usable snapshot - a new or changed configuration, or a deletion - it
// replays the whole log: that is the re-derivation.
//
// The Recorder owns a learner and drives it: each call runs the learner method
// and, on success, appends the matching record through a LogWriter; `done` runs
// once the record is committed, so the daemon acknowledges clients from there.
// It snapshots at Close() and re-derives after an episode deletion. A daemon that
// owns its learner itself uses Recover + LogWriter directly, the same way.
// Usage:
//   auto store = SqliteStore::Open(path, config);
//   auto rec = Recorder::Create(store->get(), learner_options, {});
//   rec->Observe(raw, ack); rec->Choose(ack); ... rec->Close();
// If an acknowledgement reports an error, the learner is ahead of the log and
// the store refuses appends: call Resync() (it recovers from the log).
// Not thread-safe: the brain strand owns a Recorder (the store is thread-safe).
#ifndef AIBO_STORAGE_RECORDER_H_
#define AIBO_STORAGE_RECORDER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>

#include "common/status.h"
#include "learning/learner_config.h"
#include "storage/log_writer.h"
#include "storage/replay.h"
#include "storage/store.h"

namespace aibo::storage {

// Records done and total, called during a replay every few thousand records.
using ProgressCallback = std::function<void(uint64_t done, uint64_t total)>;

struct RecoverOptions {
  ProgressCallback progress;
  uint64_t progress_every = 65536;
  // Replays the whole log even when a snapshot could be used (verification,
  // benchmarks).
  bool ignore_snapshots = false;
  // The learner's clock: shown each record's time while it is replayed, then
  // the live time again (not owned; null: the learner reads its own clock).
  learning::ReplayClock* clock = nullptr;
  // Recovery is strict: a record CheckRecord refuses (it does not decode, or
  // names a sensor count, value or action the config cannot hold) stops it
  // with that DATA_LOSS. With `salvage` such records are skipped instead and
  // counted in RecoveryStats::salvaged; nothing is removed from the log.
  bool salvage = false;
};

struct RecoveryStats {
  bool used_snapshot = false;
  uint64_t snapshot_seq = 0;
  uint64_t replayed = 0;   // records read after the snapshot
  bool rederived = false;  // the whole log replayed under a changed config
  ReplayStats replay;
  uint64_t salvaged = 0;       // damaged records skipped (RecoverOptions::salvage)
  std::string first_salvaged;  // why the first of them was skipped
  std::unordered_map<uint64_t, uint64_t> anchors;  // see Replayer
};

// REQUIRES: `learner` is fresh and built from store->config(). Clears an
// append error in the store (Store::Resume) before reading. DATA_LOSS naming
// the first damaged record (see RecoverOptions::salvage), the store's error
// when it cannot be read.
StatusOr<RecoveryStats> Recover(Store* store, learning::Learner* learner,
                                const RecoverOptions& options = {});

struct RecorderOptions {
  LogWriterOptions writer;
  RecoverOptions recover;
};

class Recorder {
 public:
  // Builds a learner from store->config() and recovers it. REQUIRES: `store`
  // outlives the Recorder.
  static StatusOr<std::unique_ptr<Recorder>> Create(
      Store* store, const learning::LearnerOptions& learner,
      const RecorderOptions& options = {});

  // The learner, for reads (Q-values, Explain). Calls that change it must go
  // through the Recorder, or the log misses them.
  const learning::Learner& learner() const { return *learner_; }
  const RecoveryStats& recovery() const { return recovery_; }
  // The log episode the next record belongs to.
  uint64_t episode() const { return writer_->episode(); }
  // The daemon's mode, stored with each episode that starts from now on.
  void set_mode(std::string mode) { writer_->set_mode(std::move(mode)); }

  // Each call does what the Learner method does; on success it appends the
  // record and `done` (may be empty) reports its commit. On a learner error
  // nothing is appended and `done` is not called.
  StatusOr<learning::StepResult> Observe(std::span<const double> raw,
                                         AckCallback done = {});
  StatusOr<learning::Choice> Choose(AckCallback done = {});
  Status Act(learning::ActionId action, learning::ActionSource source,
             AckCallback done = {});
  StatusOr<learning::FeedbackResult> Praise(AckCallback done = {});
  StatusOr<learning::FeedbackResult> Scold(AckCallback done = {});
  StatusOr<learning::FeedbackResult> JudgeEnding(bool positive, AckCallback done = {});
  Status EndEpisode(learning::Outcome outcome, AckCallback done = {});
  Status Interrupt(AckCallback done = {});
  Status RemoveRewardEntry(uint64_t id, AckCallback done = {});
  // Learner::SetLiveParams, recorded so that a replay changes them at the same
  // point. An error (INVALID_ARGUMENT naming the field) changes nothing.
  Status SetLiveParams(const learning::LiveParams& params, AckCallback done = {});
  // Installs a dream's table (Learner::ReplaceTable) and records the dream:
  // `options` over records 1..upto_seq, from the learner as it is now. A replay
  // dreams again over the same records to the same table, so REQUIRES: the
  // learner has not changed since the dream copied its inputs, and upto_seq was
  // the last record then.
  Status InstallDream(learning::QTable table, const learning::DreamOptions& options,
                      uint64_t upto_seq, AckCallback done = {});

  // Strikes a finished episode from the log and re-derives the learner without
  // it (blocking). NOT_FOUND for an unknown episode, FAILED_PRECONDITION for the
  // one in progress.
  Status DeleteEpisode(uint64_t episode, const RecoverOptions& options = {});

  // Queues a snapshot of the learner as of the last record.
  void Snapshot(AckCallback done = {}) { writer_->Snapshot(std::move(done)); }
  // Rebuilds the learner from the log (after a failed acknowledgement).
  Status Resync();
  // Snapshot, then wait for everything to be committed.
  Status Close();

 private:
  Recorder(Store* store, learning::LearnerOptions learner_options,
           RecorderOptions options)
      : store_(store),
        clock_(std::make_unique<learning::ReplayClock>(learner_options.clock)),
        learner_options_(learner_options),
        options_(std::move(options)) {
    learner_options_.clock = clock_.get();
  }
  Status Rebuild(const RecoverOptions& options);

  Store* store_;
  // The learner's clock: the caller's (or the wall clock), showing the
  // recorded times while the learner is rebuilt from the log.
  std::unique_ptr<learning::ReplayClock> clock_;
  learning::LearnerOptions learner_options_;
  RecorderOptions options_;
  std::unique_ptr<learning::Learner> learner_;
  std::unique_ptr<LogWriter> writer_;
  RecoveryStats recovery_;
  learning::Choice choice_;
};

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_RECORDER_H_
