// RecordedDriver: a LearnerDriver backed by the experience store - every
// learner event is appended to the SQLite log (storage::Recorder), the learner
// is recovered from the newest snapshot plus the log at open, and snapshots are
// written periodically and on request.
//
// Not thread-safe (the brain's strand owns it); acknowledgements arrive on the
// store's writer thread, record a failure in the health string, then run the
// caller's `done` there (the brain posts it back to its strand).
//
// A failed commit (a full disk, the page cap) leaves the learner ahead of the
// log. The next call that would change the learner first rebuilds it from the
// log (storage::Recorder::Resync), so the learner never keeps what the log
// lost and nothing acknowledged is forgotten. Then the store is left alone for
// a back-off (commit_backoff_initial, doubling after each further failure up
// to commit_backoff_max): calls that would change the learner meanwhile are
// refused with the store's error, so a full disk costs one rebuild per
// back-off, not one per frame. A commit that succeeds ends the back-off. The
// health string keeps the error until a later commit succeeds; the warning
// about it is rate-limited.
//
// A store that cannot be written (storage::Store::read_only_reason) opens
// read-only: the learner is recovered from it, reads work, health says
// "read_only: <why>", and every call that would change the learner is refused
// with FAILED_PRECONDITION saying why.
//
// Recovery is strict: a damaged log record stops it (DATA_LOSS naming the
// record) unless `salvage` is set, which skips such records and keeps saying
// how many in the health string and in Metrics::store_salvaged_records.
#ifndef AIBO_SERVER_RECORDED_DRIVER_H_
#define AIBO_SERVER_RECORDED_DRIVER_H_

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/status.h"
#include "server/learner_driver.h"
#include "server/metrics.h"

namespace aibo::server {

struct RecordedDriverOptions {
  std::string state_dir;            // the store is <state_dir>/aibod.db
  uint64_t snapshot_every = 50000;  // records between automatic snapshots
  // Caps the database at this many pages (0: no cap); a full store refuses
  // appends with RESOURCE_EXHAUSTED (storage::Store::SetPageLimit).
  uint64_t max_pages = 0;
  // Called during recovery with the records replayed so far and in all (on the
  // opening thread, every few thousand records); may be empty.
  std::function<void(uint64_t done, uint64_t total)> recovery_progress;
  // Skip damaged log records at recovery instead of refusing to start.
  bool salvage = false;
  // After a failed commit, how long calls that would change the learner are
  // refused before the store is tried again (doubling to the max).
  std::chrono::milliseconds commit_backoff_initial{250};
  std::chrono::milliseconds commit_backoff_max{30000};
  // Where the store's state is shown on /metrics (not owned; may be null).
  Metrics* metrics = nullptr;
};

// Opens (or creates) the store and recovers the learner from it. Errors name
// the file: a store held by another aibod, a corrupt file, a config the log
// cannot be re-derived under.
StatusOr<std::unique_ptr<LearnerDriver>> OpenRecordedDriver(
    const RecordedDriverOptions& options, const learning::LearnerConfig& config,
    const learning::LearnerOptions& learner);

}  // namespace aibo::server

#endif  // AIBO_SERVER_RECORDED_DRIVER_H_
