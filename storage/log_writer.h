// LogWriter: turns learner calls, reported right after the learner accepted
// them, into log records - for a daemon that owns its learner and hands every
// event to storage (the brain's experience sink does exactly this).
//
// It numbers the log's episodes (independent of the learner's own counter, which
// a re-derivation without a deleted episode would shift), remembers which record
// created each reward entry (so removals survive a re-derivation under another
// discretization), and writes a snapshot every `snapshot_every` records.
// REQUIRES: every event that changes the learner is reported, in order, right
// after the call; otherwise the log and the learner part ways.
// Not thread-safe: the brain strand owns it (the store is thread-safe).
#ifndef AIBO_STORAGE_LOG_WRITER_H_
#define AIBO_STORAGE_LOG_WRITER_H_

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>

#include "common/status.h"
#include "learning/clock.h"
#include "learning/dreamer.h"
#include "learning/learner.h"
#include "storage/replay.h"
#include "storage/store.h"

namespace aibo::storage {

struct LogWriterOptions {
  // Records between automatic snapshots (0: only Snapshot()).
  uint64_t snapshot_every = 50000;
  // Stamps records the learner does not stamp; null: the system clock. Not owned.
  const learning::Clock* clock = nullptr;
};

class LogWriter {
 public:
  // `learner` was just recovered from `store` (see Recover) and `anchors` are
  // RecoveryStats::anchors. Neither pointer is owned; both must outlive this.
  static StatusOr<std::unique_ptr<LogWriter>> Create(
      Store* store, const learning::Learner* learner,
      std::unordered_map<uint64_t, uint64_t> anchors,
      const LogWriterOptions& options = {});

  // The log episode the next record belongs to.
  uint64_t episode() const { return episode_; }
  // The daemon's mode, stored with each episode that starts from now on.
  void set_mode(std::string mode) { mode_ = std::move(mode); }

  // Each appends one record; `done` (may be empty) reports its commit.
  void Frame(std::span<const double> raw, const learning::StepResult& result,
             AckCallback done = {});
  void Action(learning::ActionId action, learning::ActionSource source,
              std::span<const float> probabilities, AckCallback done = {});
  void Feedback(bool positive, const learning::FeedbackResult& result,
                AckCallback done = {});
  void EpisodeEnd(learning::Outcome outcome, AckCallback done = {});
  // A judgement of the ending the robot reached itself (Learner::JudgeEnding):
  // a record outside the running episode that names the log episode judged,
  // the last one that ended.
  void EndingJudged(bool positive, const learning::FeedbackResult& result,
                    AckCallback done = {});
  void Interrupt(AckCallback done = {});
  void RewardEntryRemoved(uint64_t id, AckCallback done = {});
  // Appends the deletion of a finished episode and waits for its commit; the
  // caller then re-derives its learner (Recover into a fresh one). NOT_FOUND for
  // an unknown episode, FAILED_PRECONDITION for the one in progress.
  Status EpisodeDeleted(uint64_t episode);
  // A change of the learner's live parameters (already made).
  void ParamsChanged(const learning::LiveParams& params, AckCallback done = {});
  // A dream over records 1..upto_seq whose table the learner now has.
  void DreamInstalled(const learning::DreamOptions& options, uint64_t upto_seq,
                      AckCallback done = {});

  // Queues a snapshot of the learner as of the last record; SaveState() is the
  // only work done on the caller's thread.
  void Snapshot(AckCallback done = {});

 private:
  LogWriter(Store* store, const learning::Learner* learner, LogWriterOptions options)
      : store_(store), learner_(learner), options_(options) {}
  LogRecord Base(RecordKind kind) const;
  void Append(LogRecord record, uint64_t feedback_entry, AckCallback done);
  // Appends a record outside any episode (see LogRecord::in_episode).
  void AppendOutside(LogRecord record, AckCallback done);
  int64_t Now() const;

  Store* store_;
  const learning::Learner* learner_;
  LogWriterOptions options_;
  Replayer anchors_{nullptr};  // bookkeeping of reward entry origins only
  size_t reward_size_ = 0;     // the reward model's size after the last event
  uint64_t episode_ = 1;
  uint64_t max_episode_ = 0;
  uint64_t last_ended_ = 0;  // the log episode that ended last (0: none)
  bool episode_started_ = false;
  std::string mode_;
  uint64_t since_snapshot_ = 0;
};

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_LOG_WRITER_H_
