#include "storage/detail/file_checks.h"

#include <sys/stat.h>

#include <cstring>
#include <fstream>
#include <memory>

#include "storage/config_codec.h"
#include "storage/detail/sqlite.h"
#include "storage/sqlite_store.h"

namespace aibo::storage::detail {
namespace {

// Checks what can be checked without SQLite, which might otherwise treat a
// damaged file as something to repair or overwrite.
Status PrecheckFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return UnavailableError("cannot read database " + path);
  char header[100] = {};
  in.read(header, sizeof header);
  const std::streamsize got = in.gcount();
  struct stat st {};
  ::stat(path.c_str(), &st);
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (got < static_cast<std::streamsize>(sizeof header)) {
    return DataLossError("database " + path + " is truncated or not a database: " +
                         std::to_string(size) + " bytes, shorter than an SQLite header");
  }
  if (std::memcmp(header, "SQLite format 3", 16) != 0) {
    return DataLossError("database " + path +
                         " is not an SQLite database (file is not a database)");
  }
  const auto* u = reinterpret_cast<const unsigned char*>(header);
  uint64_t page_size = (static_cast<uint64_t>(u[16]) << 8) | u[17];
  if (page_size == 1) page_size = 65536;
  if (page_size < 512 || (page_size & (page_size - 1)) != 0) {
    return DataLossError("database " + path + " has a damaged header (page size " +
                         std::to_string(page_size) + ")");
  }
  if (size % page_size != 0) {
    return DataLossError("database " + path + " is truncated: " + std::to_string(size) +
                         " bytes is not a whole number of " + std::to_string(page_size) +
                         "-byte pages");
  }
  const uint64_t header_pages =
      (static_cast<uint64_t>(u[28]) << 24) | (u[29] << 16) | (u[30] << 8) | u[31];
  struct stat wal {};
  const bool has_wal = ::stat((path + "-wal").c_str(), &wal) == 0 && wal.st_size > 0;
  auto be32 = [&](int at) {
    return (static_cast<uint64_t>(u[at]) << 24) | (u[at + 1] << 16) | (u[at + 2] << 8) |
           u[at + 3];
  };
  // The header's page count is only meaningful while it is marked valid.
  const bool count_valid = be32(24) == be32(92);
  if (!has_wal && count_valid && header_pages > size / page_size) {
    return DataLossError("database " + path + " is truncated: its header counts " +
                         std::to_string(header_pages) + " pages, the file holds " +
                         std::to_string(size / page_size));
  }
  return Status::Ok();
}

StatusOr<std::string> CurrentConfigText(Db* db) {
  AIBO_ASSIGN_OR_RETURN(Stmt q,
                        Stmt::Prepare(db,
                                      "SELECT c.text FROM meta m JOIN configs c ON "
                                      "c.hash = CAST(m.value AS INTEGER) WHERE "
                                      "m.key = 'current_config'"));
  AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
  return row ? q.Text(0) : std::string();
}

}  // namespace

StatusOr<CheckedFile> CheckFile(const std::string& path, int busy_timeout_ms,
                                bool check_integrity) {
  AIBO_RETURN_IF_ERROR(PrecheckFile(path));
  CheckedFile file;
  // A read-only connection for the checks: it never writes, and closing it
  // never checkpoints a leftover WAL into a file that turned out damaged.
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> check,
                        Db::Open(path, SQLITE_OPEN_READONLY, busy_timeout_ms));
  AIBO_ASSIGN_OR_RETURN(int64_t version, QueryInt(check.get(), "PRAGMA user_version"));
  file.schema_version = static_cast<int>(version);
  if (file.schema_version > kSchemaVersion) {
    return FailedPreconditionError(
        "database " + path + " has schema version " +
        std::to_string(file.schema_version) + ", newer than this build's " +
        std::to_string(kSchemaVersion) + "; refusing to open it (use a newer aibod)");
  }
  if (check_integrity) {
    AIBO_ASSIGN_OR_RETURN(Stmt q, Stmt::Prepare(check.get(), "PRAGMA quick_check"));
    AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
    const std::string verdict = row ? q.Text(0) : "no result";
    if (verdict != "ok") {
      return DataLossError("database " + path +
                           " failed its integrity check: " + verdict);
    }
  }
  if (file.schema_version >= 1) {
    AIBO_ASSIGN_OR_RETURN(file.config_text, CurrentConfigText(check.get()));
  }
  return file;
}

StatusOr<bool> CheckConfigChange(const std::string& path, const std::string& stored_text,
                                 const std::string& text) {
  if (stored_text.empty() || stored_text == text) return false;
  ConfigDiff diff = DiffConfigs(stored_text, text);
  if (!diff.rederivable) {
    return FailedPreconditionError(
        "store " + path + " cannot be opened with this learner configuration: " +
        diff.message + "; the log cannot be re-derived across that change");
  }
  return true;
}

}  // namespace aibo::storage::detail
