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
// lost and nothing acknowledged is forgotten; if the store still cannot
// commit, that call's acknowledgement fails the same way. The health string
// keeps the error until a later commit succeeds.
#ifndef AIBO_SERVER_RECORDED_DRIVER_H_
#define AIBO_SERVER_RECORDED_DRIVER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/status.h"
#include "server/learner_driver.h"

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
};

// Opens (or creates) the store and recovers the learner from it. Errors name
// the file: a store held by another aibod, a corrupt file, a config the log
// cannot be re-derived under.
StatusOr<std::unique_ptr<LearnerDriver>> OpenRecordedDriver(
    const RecordedDriverOptions& options, const learning::LearnerConfig& config,
    const learning::LearnerOptions& learner);

}  // namespace aibo::server

#endif  // AIBO_SERVER_RECORDED_DRIVER_H_
