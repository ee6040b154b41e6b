// LockFile: an exclusive advisory lock (flock) on a file beside the database,
// holding the owner's pid, so a second daemon opening the same store is refused.
// The kernel drops the lock when the holder dies, so a stale file from a killed
// process never blocks. Not thread-safe; one owner.
#ifndef AIBO_STORAGE_DETAIL_LOCK_FILE_H_
#define AIBO_STORAGE_DETAIL_LOCK_FILE_H_

#include <memory>
#include <string>

#include "common/status.h"

namespace aibo::storage::detail {

class LockFile {
 public:
  // FAILED_PRECONDITION naming the holder's pid when another process (or another
  // open in this one) holds the lock.
  static StatusOr<std::unique_ptr<LockFile>> Acquire(const std::string& path,
                                                     const std::string& what);
  ~LockFile();
  LockFile(const LockFile&) = delete;
  LockFile& operator=(const LockFile&) = delete;

 private:
  explicit LockFile(int fd) : fd_(fd) {}
  int fd_;
};

}  // namespace aibo::storage::detail

#endif  // AIBO_STORAGE_DETAIL_LOCK_FILE_H_
