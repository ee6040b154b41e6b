// RecordedDriver: a LearnerDriver backed by the experience store - every
// learner event is appended to the SQLite log (storage::Recorder), the learner
// is recovered from the newest snapshot plus the log at open, and snapshots are
// written periodically and on request.
//
// Not thread-safe (the brain's strand owns it); acknowledgements arrive on the
// store's writer thread, record a failure in the health string, then run the
// caller's `done` there (the brain posts it back to its strand).
#ifndef AIBO_SERVER_RECORDED_DRIVER_H_
#define AIBO_SERVER_RECORDED_DRIVER_H_

#include <cstdint>
#include <memory>
#include <string>

#include "common/status.h"
#include "server/learner_driver.h"

namespace aibo::server {

struct RecordedDriverOptions {
  std::string state_dir;            // the store is <state_dir>/aibod.db
  uint64_t snapshot_every = 50000;  // records between automatic snapshots
};

// Opens (or creates) the store and recovers the learner from it. Errors name
// the file: a store held by another aibod, a corrupt file, a config the log
// cannot be re-derived under.
StatusOr<std::unique_ptr<LearnerDriver>> OpenRecordedDriver(
    const RecordedDriverOptions& options, const learning::LearnerConfig& config,
    const learning::LearnerOptions& learner);

}  // namespace aibo::server

#endif  // AIBO_SERVER_RECORDED_DRIVER_H_
