// The checks Open makes before anything writes to a database, each refusing a
// file it must not touch: a damaged or foreign header (read without SQLite,
// which might otherwise treat it as something to repair or overwrite), a newer
// schema, a failed quick_check, and a learner configuration the log cannot be
// re-derived under. A refused file is left as it was: the checks read it
// through a read-only connection that never checkpoints a leftover WAL.
// Stateless; safe from any thread.
#ifndef AIBO_STORAGE_DETAIL_FILE_CHECKS_H_
#define AIBO_STORAGE_DETAIL_FILE_CHECKS_H_

#include <string>

#include "common/status.h"

namespace aibo::storage::detail {

// What an existing database holds, as far as Open needs to know.
struct CheckedFile {
  int schema_version = 0;   // PRAGMA user_version
  std::string config_text;  // the current config (EncodeConfig); empty if none
};

// Checks the existing database at `path`. UNAVAILABLE when it cannot be read;
// DATA_LOSS naming the damage for a truncated, foreign or corrupt file (the
// integrity check only when `check_integrity`); FAILED_PRECONDITION for a
// schema newer than kSchemaVersion.
StatusOr<CheckedFile> CheckFile(const std::string& path, int busy_timeout_ms,
                                bool check_integrity);

// Whether the log at `path`, recorded under `stored_text`, can be re-derived
// under `text` (both EncodeConfig): false when they are equal or nothing is
// stored yet, true when they differ re-derivably; FAILED_PRECONDITION naming the
// field otherwise.
StatusOr<bool> CheckConfigChange(const std::string& path, const std::string& stored_text,
                                 const std::string& text);

}  // namespace aibo::storage::detail

#endif  // AIBO_STORAGE_DETAIL_FILE_CHECKS_H_
