// Reads: the Store's read methods, each on its own read-only connection, so
// they see committed data only and never wait for the writer thread; or, made
// over one connection in a read transaction (Store::ReadConsistent), all on it,
// so they see one state of the store.
// Thread-safety: const and stateless past construction; safe from any thread,
// except over a pinned connection, which belongs to its caller's thread.
#ifndef AIBO_STORAGE_DETAIL_READS_H_
#define AIBO_STORAGE_DETAIL_READS_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "learning/reward_model.h"
#include "storage/detail/sqlite.h"
#include "storage/store.h"

namespace aibo::storage::detail {

class Reads {
 public:
  Reads(std::string path, int busy_timeout_ms)
      : path_(std::move(path)), busy_timeout_ms_(busy_timeout_ms) {}
  // Every read on `pinned` (not owned), which is in a read transaction.
  explicit Reads(Db* pinned)
      : path_(pinned->path()), busy_timeout_ms_(0), pinned_(pinned) {}

  // As the Store methods of the same names.
  StatusOr<std::vector<StoredConfig>> Configs() const;
  // The whole pass runs in one read transaction, so it sees one state of the log.
  Status ReadLog(uint64_t after_seq,
                 const std::function<Status(const LogRecord&)>& fn) const;
  StatusOr<uint64_t> CountRecords(uint64_t after_seq) const;
  StatusOr<std::optional<Snapshot>> LatestSnapshot(uint64_t config_hash,
                                                   uint64_t min_seq) const;
  // Without the learner state bytes.
  StatusOr<std::vector<Snapshot>> ListSnapshots() const;
  StatusOr<std::vector<EpisodeInfo>> Episodes() const;
  StatusOr<std::vector<learning::RewardEntry>> RewardEntries() const;

 private:
  // A fresh read-only connection, or the pinned one (not deleted).
  StatusOr<std::shared_ptr<Db>> Open() const;

  const std::string path_;
  const int busy_timeout_ms_;
  Db* const pinned_ = nullptr;
};

}  // namespace aibo::storage::detail

#endif  // AIBO_STORAGE_DETAIL_READS_H_
