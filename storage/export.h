// Export of the log for analysis (pandas, R) and import into a fresh store.
//
// JSON Lines: a `config` line, one `episode` line per episode, then one `record`
// line per log record in sequence order (all fields, raw sensor values by name).
// ImportJsonl reads exactly that back. CSV: one row per observed frame with a
// column per sensor, and one row per episode.
// The functions only read from (or append to) the Store; thread-safe as it is.
// Each export writes as it reads, so `out` may stream (Control.Export sends it
// in chunks); once `out` fails the export stops at the next record with
// UNAVAILABLE.
#ifndef AIBO_STORAGE_EXPORT_H_
#define AIBO_STORAGE_EXPORT_H_

#include <istream>
#include <ostream>

#include "common/status.h"
#include "storage/store.h"

namespace aibo::storage {

struct ExportOptions {
  bool include_deleted = false;  // records of deleted episodes (JSONL keeps deletions)
};

Status ExportJsonl(const Store& store, std::ostream* out,
                   const ExportOptions& options = {});
Status ExportTransitionsCsv(const Store& store, std::ostream* out,
                            const ExportOptions& options = {});
Status ExportEpisodesCsv(const Store& store, std::ostream* out,
                         const ExportOptions& options = {});

// Appends the records of a JSONL export to `store`, which must be empty; waits
// until all are committed. INVALID_ARGUMENT names the bad line; FAILED_PRECONDITION
// when the store is not empty or the export's config cannot be re-derived under
// the store's.
Status ImportJsonl(std::istream* in, Store* store);

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_EXPORT_H_
