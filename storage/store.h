// Store: the experience log and the Q-table snapshots derived from it.
//
// The log is the truth: every learner event is appended as a LogRecord and
// acknowledged only once committed; a snapshot is a learner's SaveState() bytes
// with the log position they cover, so recovery loads the newest usable snapshot
// and replays the records after it (Recover in recorder.h). This interface hides the
// database so a server-backed store can be added later; SqliteStore
// (sqlite_store.h) is the implementation.
//
// Thread-safety: every method may be called from any thread. Append and
// WriteSnapshot only queue work for the store's writer thread; acknowledgement
// callbacks run on that thread and must not block. Reads use their own
// connections and see committed data only.
#ifndef AIBO_STORAGE_STORE_H_
#define AIBO_STORAGE_STORE_H_

#include <cstdint>
#include <functional>
#include <future>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/status.h"
#include "learning/learner_config.h"
#include "storage/log_record.h"

namespace aibo::storage {

// Called once, on the writer thread, when the record or snapshot is committed
// (OK) or cannot be (the error).
using AckCallback = std::function<void(const Status&)>;

struct Snapshot {
  uint64_t id = 0;          // assigned by the store
  uint64_t covers_seq = 0;  // the learner state after applying records 1..covers_seq
  uint64_t config_hash = 0;
  int64_t time_micros = 0;
  std::string learner_state;  // Learner::SaveState()
  // When set (and learner_state empty), the writer thread calls it to produce
  // learner_state: Learner::CaptureState(), so the brain pauses only to copy.
  std::function<std::string()> capture;
  // Reward entry id -> seq of the record that created it (see Replayer).
  std::unordered_map<uint64_t, uint64_t> anchors;
  // The reward model at covers_seq, for listing without a learner.
  std::vector<learning::RewardEntry> reward_entries;
};

struct EpisodeInfo {
  uint64_t id = 0;
  int64_t start_micros = 0;
  int64_t end_micros = 0;  // 0 while the episode is open
  bool finished = false;
  learning::Outcome outcome = learning::Outcome::kNone;
  std::string mode;
  uint64_t config_hash = 0;
  uint64_t first_seq = 0;
  uint64_t last_seq = 0;
  uint64_t transitions = 0;
  bool deleted = false;
  uint64_t deleted_seq = 0;  // the deletion record
};

struct StoredConfig {
  uint64_t hash = 0;
  std::string text;        // EncodeConfig
  uint64_t first_seq = 0;  // the first record made under it
  int64_t time_micros = 0;
};

class Store {
 public:
  virtual ~Store() = default;

  // The configuration the store was opened with, and what it replaced.
  virtual const learning::LearnerConfig& config() const = 0;
  virtual uint64_t config_hash() const = 0;
  // True when the stored configuration differed (re-derivably) from the one
  // given at open: the learner must be re-derived from the whole log.
  virtual bool config_changed() const = 0;
  virtual StatusOr<std::vector<StoredConfig>> Configs() const = 0;

  // Empty when the store can be written; otherwise why it cannot (the file has
  // no write permission, or SQLite could open it for reading only). Such a
  // store is opened read-only and never writes its file: Append and
  // WriteSnapshot fail at once (through `done`) with FAILED_PRECONDITION
  // carrying the reason; reads work.
  virtual const std::string& read_only_reason() const = 0;

  // Queues `record` (its seq is assigned here, in call order) and returns the
  // seq. `done` runs once it is committed or has failed. After a failed commit
  // the store refuses further appends with the same error until Resume(): the
  // caller's learner is ahead of the log and must be recovered first.
  virtual uint64_t Append(LogRecord record, AckCallback done) = 0;
  // The same, acknowledged through a future.
  std::future<Status> Append(LogRecord record, uint64_t* seq = nullptr);

  // Queues a snapshot; it is written in the writer thread after every record
  // appended before it, and the oldest snapshots beyond the configured count
  // are pruned. Refused (through `done`) after a failed append.
  virtual void WriteSnapshot(Snapshot snapshot, AckCallback done) = 0;

  // Blocks until everything queued so far is committed or failed; returns the
  // store's error state (OK when healthy).
  virtual Status Flush() = 0;
  // The seq of the last record queued, and of the last one committed.
  virtual uint64_t last_seq() const = 0;
  virtual uint64_t committed_seq() const = 0;

  // Clears the error left by a failed commit so appends work again. REQUIRES:
  // the caller rebuilt its learner from the log (Recover does both).
  virtual Status Resume() = 0;

  // Calls `fn` for every committed record with seq > after_seq, in order;
  // stops at the first non-OK status fn returns and returns it.
  virtual Status ReadLog(uint64_t after_seq,
                         const std::function<Status(const LogRecord&)>& fn) const = 0;
  virtual StatusOr<uint64_t> CountRecords(uint64_t after_seq) const = 0;
  // The newest snapshot under `config_hash` covering at least `min_seq`, if any.
  virtual StatusOr<std::optional<Snapshot>> LatestSnapshot(uint64_t config_hash,
                                                           uint64_t min_seq) const = 0;
  virtual StatusOr<std::vector<Snapshot>> ListSnapshots() const = 0;
  virtual StatusOr<std::vector<EpisodeInfo>> Episodes() const = 0;
  // Runs `fn` with a view of the store whose reads (ReadLog, Episodes, ...)
  // all see one committed state of it, in one read transaction on one
  // connection: an export's episode lines and records agree however the
  // writer goes on. The view is valid inside `fn` only, on this thread; it
  // refuses writes (FAILED_PRECONDITION). Returns fn's status, or the error of
  // opening the connection.
  virtual Status ReadConsistent(
      const std::function<Status(const Store& view)>& fn) const = 0;
  // The reward entries stored with the newest snapshot.
  virtual StatusOr<std::vector<learning::RewardEntry>> RewardEntries() const = 0;

  // Limits the database to `pages` pages (0: no limit); a full database fails
  // appends with RESOURCE_EXHAUSTED. Runs on the writer thread.
  virtual Status SetPageLimit(uint64_t pages) = 0;
};

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_STORE_H_
