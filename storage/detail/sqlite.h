// Thin RAII wrappers over the SQLite C API, with errors as Status.
//
// A Db is one connection; a Stmt one prepared statement on it. Neither is
// thread-safe: each belongs to one thread (the writer, or one reader call).
#ifndef AIBO_STORAGE_DETAIL_SQLITE_H_
#define AIBO_STORAGE_DETAIL_SQLITE_H_

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "common/status.h"

namespace aibo::storage::detail {

// Maps an SQLite result code to a Status naming the file and what failed:
// FULL -> RESOURCE_EXHAUSTED, CORRUPT/NOTADB -> DATA_LOSS, BUSY/LOCKED ->
// UNAVAILABLE, READONLY/PERM -> PERMISSION_DENIED, others INTERNAL.
Status SqliteError(int rc, sqlite3* db, std::string_view path, std::string_view what);

class Db {
 public:
  // flags: SQLITE_OPEN_* (NOMUTEX is added: one thread per connection).
  static StatusOr<std::unique_ptr<Db>> Open(const std::string& path, int flags,
                                            int busy_timeout_ms);
  ~Db();
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  sqlite3* get() const { return db_; }
  const std::string& path() const { return path_; }
  // Runs statements without results.
  Status Exec(std::string_view sql);
  Status Error(int rc, std::string_view what) const {
    return SqliteError(rc, db_, path_, what);
  }

 private:
  Db(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  sqlite3* db_;
  std::string path_;
};

class Stmt {
 public:
  Stmt() = default;
  static StatusOr<Stmt> Prepare(Db* db, std::string_view sql);
  ~Stmt();
  Stmt(Stmt&& o) noexcept : db_(o.db_), stmt_(o.stmt_) { o.stmt_ = nullptr; }
  Stmt& operator=(Stmt&& o) noexcept;
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  // Parameters are 1-based, as in SQLite. Blob and text bytes must outlive Step().
  void Bind(int i, int64_t v) { sqlite3_bind_int64(stmt_, i, v); }
  void BindU(int i, uint64_t v) { sqlite3_bind_int64(stmt_, i, static_cast<int64_t>(v)); }
  void Bind(int i, double v) { sqlite3_bind_double(stmt_, i, v); }
  void Bind(int i, std::string_view text) {
    sqlite3_bind_text(stmt_, i, text.data(), static_cast<int>(text.size()),
                      SQLITE_STATIC);
  }
  void BindBlob(int i, const void* p, size_t n) {
    sqlite3_bind_blob(stmt_, i, n == 0 ? "" : p, static_cast<int>(n), SQLITE_STATIC);
  }
  void BindNull(int i) { sqlite3_bind_null(stmt_, i); }

  // True when a row is ready, false when done; the error otherwise.
  StatusOr<bool> Step();
  // Steps a statement that returns no rows, then resets it.
  Status Run();
  void Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }

  int64_t Int(int col) const { return sqlite3_column_int64(stmt_, col); }
  uint64_t UInt(int col) const { return static_cast<uint64_t>(Int(col)); }
  double Double(int col) const { return sqlite3_column_double(stmt_, col); }
  bool IsNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  std::string Text(int col) const;
  std::string_view Blob(int col) const;

 private:
  Db* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;
};

// The first column of the first row `sql` returns, or 0 when it returns none.
StatusOr<int64_t> QueryInt(Db* db, const char* sql);

}  // namespace aibo::storage::detail

#endif  // AIBO_STORAGE_DETAIL_SQLITE_H_
