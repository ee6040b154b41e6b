// The on-disk schema: the forward migrations that bring a database to
// kSchemaVersion (storage/sqlite_store.h), and the byte format of the blobs the
// tables hold. Stateless; safe from any thread with its own connection.
#ifndef AIBO_STORAGE_DETAIL_SCHEMA_H_
#define AIBO_STORAGE_DETAIL_SCHEMA_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>

#include "common/status.h"
#include "storage/detail/sqlite.h"

namespace aibo::storage::detail {

// Brings `db` from schema version `from` to kSchemaVersion in one IMMEDIATE
// transaction; on error it is rolled back and the status names the version.
Status Migrate(Db* db, int from);

// snapshots.anchors: (reward entry id, seq) pairs of native-endian uint64, in
// id order, so equal anchors give equal bytes.
std::string EncodeAnchors(const std::unordered_map<uint64_t, uint64_t>& anchors);
// A trailing partial pair is ignored.
std::unordered_map<uint64_t, uint64_t> DecodeAnchors(std::string_view blob);

}  // namespace aibo::storage::detail

#endif  // AIBO_STORAGE_DETAIL_SCHEMA_H_
