// SqliteStore: the Store on one SQLite file (WAL mode), with one writer thread.
//
// Open checks the file before anything writes to it (header, schema version,
// quick_check), takes an exclusive lock beside it (`<path>.lock`, holding the
// pid), applies forward schema migrations in one transaction, and compares the
// learner configuration with the one the log was recorded under.
// The writer thread owns the write connection and commits queued records in
// IMMEDIATE transactions of at most `max_batch_records`, waiting at most
// `max_batch_delay` for a batch to fill. Reads open their own connections.
// Thread-safety: as Store.
#ifndef AIBO_STORAGE_SQLITE_STORE_H_
#define AIBO_STORAGE_SQLITE_STORE_H_

#include <chrono>
#include <memory>
#include <string>

#include "common/status.h"
#include "learning/clock.h"
#include "learning/learner_config.h"
#include "storage/store.h"

namespace aibo::storage {

// The schema this build writes; PRAGMA user_version of a current database.
inline constexpr int kSchemaVersion = 2;

struct StoreOptions {
  size_t max_batch_records = 256;
  std::chrono::microseconds max_batch_delay{20000};
  // Snapshots kept; older ones are pruned as new ones are written (>= 1).
  int keep_snapshots = 3;
  int busy_timeout_ms = 5000;
  // PRAGMA quick_check at open (linear in the file size).
  bool check_integrity = true;
  // synchronous=FULL: a commit survives power loss, not only a crash.
  bool durable = true;
  // Page limit from the start (0: none); see Store::SetPageLimit.
  uint64_t page_limit = 0;
  // Stamps configs and snapshots; null: the system clock. Not owned.
  const learning::Clock* clock = nullptr;
};

class SqliteStore {
 public:
  // Opens or creates the store at `path` for a learner built from `config`.
  // Errors name the file: DATA_LOSS for a corrupt, truncated or foreign file;
  // FAILED_PRECONDITION for a newer schema, a lock held by another process
  // (with its pid), or a config the log cannot be re-derived under (naming the
  // field). In all these cases the file is left untouched. A file that cannot
  // be written (no write permission in its mode - honoured also for root - or
  // one SQLite opens read-only) opens read-only (Store::read_only_reason);
  // FAILED_PRECONDITION when it would need writing first (a migration, a
  // changed config).
  static StatusOr<std::unique_ptr<Store>> Open(const std::string& path,
                                               const learning::LearnerConfig& config,
                                               const StoreOptions& options = {});
};

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_SQLITE_STORE_H_
