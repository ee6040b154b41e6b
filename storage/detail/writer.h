// Writer: the store's writer thread, its queue and the write connection.
//
// Records are numbered in call order as they are queued and committed in
// IMMEDIATE transactions of at most `max_batch_records`; a lone record waits at
// most `max_batch_delay` for company. Snapshots and tasks run alone, in queue
// order. After a failed commit every later append is refused with its error
// until Resume(). Destruction drains the queue, then stops the thread.
// Thread-safety: every method may be called from any thread; callbacks and
// tasks run on the writer thread and must not block.
#ifndef AIBO_STORAGE_DETAIL_WRITER_H_
#define AIBO_STORAGE_DETAIL_WRITER_H_

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "common/mutex.h"
#include "common/status.h"
#include "common/thread_annotations.h"
#include "learning/clock.h"
#include "storage/detail/sqlite.h"
#include "storage/store.h"

namespace aibo::storage::detail {

struct WriterOptions {
  std::string path;          // names the store in errors
  uint64_t config_hash = 0;  // recorded with each episode opened
  size_t max_batch_records = 256;
  std::chrono::microseconds max_batch_delay{20000};
  int keep_snapshots = 3;
  const learning::Clock* clock = nullptr;  // stamps snapshots; not owned, not null
};

class Writer {
 public:
  // Takes `db`, a write connection whose schema is current and whose log ends
  // at `committed_seq`, and starts the thread. INTERNAL when a statement does
  // not prepare.
  static StatusOr<std::unique_ptr<Writer>> Start(std::unique_ptr<Db> db,
                                                 WriterOptions options,
                                                 uint64_t committed_seq);
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // As Store::Append, WriteSnapshot, Flush, last_seq, committed_seq, Resume.
  uint64_t Append(LogRecord record, AckCallback done) EXCLUDES(mu_);
  void WriteSnapshot(Snapshot snapshot, AckCallback done) EXCLUDES(mu_);
  Status Flush() EXCLUDES(mu_);
  uint64_t last_seq() const EXCLUDES(mu_);
  uint64_t committed_seq() const EXCLUDES(mu_);
  Status Resume() EXCLUDES(mu_);
  // Runs `task` on the writer thread after everything queued before it and
  // returns its status.
  Status Run(std::function<Status(Db*)> task) EXCLUDES(mu_);

 private:
  struct Item {
    LogRecord record;
    std::unique_ptr<Snapshot> snapshot;  // set for a snapshot
    std::function<Status()> task;        // set for work on the write connection
    AckCallback done;
    bool is_record() const { return snapshot == nullptr && task == nullptr; }
  };

  struct Statements {
    Stmt insert_log, open_episode, touch_episode, end_episode, delete_episode, begin,
        commit;
  };

  Writer(std::unique_ptr<Db> db, WriterOptions options, uint64_t committed_seq);
  void Enqueue(Item item) EXCLUDES(mu_);
  void Loop() EXCLUDES(mu_);
  void CommitRecords(std::vector<Item>* batch) EXCLUDES(mu_);
  Status InsertAll(const std::vector<Item>& batch, uint64_t* last);
  Status WriteSnapshotNow(Snapshot& snap) EXCLUDES(mu_);

  const WriterOptions options_;
  std::unique_ptr<Db> db_;             // writer thread only, once started
  Statements stmts_;                   // writer thread only
  uint64_t open_episode_ = 0;          // writer thread only
  uint64_t pending_open_episode_ = 0;  // writer thread only

  mutable Mutex mu_;
  CondVar cv_;  // the queue grew, or the writer is stopping
  std::deque<Item> queue_ GUARDED_BY(mu_);
  size_t queued_records_ GUARDED_BY(mu_) = 0;
  size_t queued_controls_ GUARDED_BY(mu_) = 0;
  bool stop_ GUARDED_BY(mu_) = false;
  uint64_t last_seq_ GUARDED_BY(mu_) = 0;
  uint64_t committed_seq_ GUARDED_BY(mu_) = 0;
  Status error_ GUARDED_BY(mu_);
  std::thread thread_;
};

}  // namespace aibo::storage::detail

#endif  // AIBO_STORAGE_DETAIL_WRITER_H_
