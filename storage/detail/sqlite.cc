#include "storage/detail/sqlite.h"

namespace aibo::storage::detail {

Status SqliteError(int rc, sqlite3* db, std::string_view path, std::string_view what) {
  std::string m(path);
  m += ": ";
  m += what;
  m += ": ";
  m += sqlite3_errstr(rc);
  if (db != nullptr) {
    const char* detail = sqlite3_errmsg(db);
    if (detail != nullptr && std::string_view(detail) != sqlite3_errstr(rc)) {
      m += " (";
      m += detail;
      m += ")";
    }
  }
  switch (rc & 0xff) {
    case SQLITE_FULL:
      return ResourceExhaustedError(m + "; free disk space or raise the page limit");
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return DataLossError(m);
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return UnavailableError(m);
    case SQLITE_READONLY:
    case SQLITE_PERM:
      return PermissionDeniedError(m);
    case SQLITE_CANTOPEN:
      return UnavailableError(m);
    default:
      return InternalError(m);
  }
}

StatusOr<std::unique_ptr<Db>> Db::Open(const std::string& path, int flags,
                                       int busy_timeout_ms) {
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &db, flags | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    Status s = SqliteError(rc, db, path, "cannot open");
    sqlite3_close(db);
    return s;
  }
  sqlite3_extended_result_codes(db, 1);
  sqlite3_busy_timeout(db, busy_timeout_ms);
  return std::unique_ptr<Db>(new Db(db, path));
}

Db::~Db() { sqlite3_close(db_); }

Status Db::Exec(std::string_view sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, std::string(sql).c_str(), nullptr, nullptr, &err);
  sqlite3_free(err);
  if (rc != SQLITE_OK) return Error(rc, std::string(sql.substr(0, 60)));
  return Status::Ok();
}

StatusOr<Stmt> Stmt::Prepare(Db* db, std::string_view sql) {
  Stmt s;
  s.db_ = db;
  const int rc = sqlite3_prepare_v3(db->get(), sql.data(), static_cast<int>(sql.size()),
                                    SQLITE_PREPARE_PERSISTENT, &s.stmt_, nullptr);
  if (rc != SQLITE_OK)
    return db->Error(rc, "prepare '" + std::string(sql.substr(0, 60)) + "'");
  return s;
}

Stmt::~Stmt() { sqlite3_finalize(stmt_); }

Stmt& Stmt::operator=(Stmt&& o) noexcept {
  if (this != &o) {
    sqlite3_finalize(stmt_);
    db_ = o.db_;
    stmt_ = o.stmt_;
    o.stmt_ = nullptr;
  }
  return *this;
}

StatusOr<bool> Stmt::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  Status s =
      db_->Error(rc, "statement '" + std::string(sqlite3_sql(stmt_)).substr(0, 60) + "'");
  sqlite3_reset(stmt_);
  return s;
}

Status Stmt::Run() {
  StatusOr<bool> r = Step();
  Reset();
  if (!r.ok()) return r.status();
  return Status::Ok();
}

std::string Stmt::Text(int col) const {
  const unsigned char* p = sqlite3_column_text(stmt_, col);
  return p == nullptr
             ? std::string()
             : std::string(reinterpret_cast<const char*>(p),
                           static_cast<size_t>(sqlite3_column_bytes(stmt_, col)));
}

std::string_view Stmt::Blob(int col) const {
  const void* p = sqlite3_column_blob(stmt_, col);
  const int n = sqlite3_column_bytes(stmt_, col);
  return p == nullptr ? std::string_view()
                      : std::string_view(static_cast<const char*>(p), n);
}

StatusOr<int64_t> QueryInt(Db* db, const char* sql) {
  AIBO_ASSIGN_OR_RETURN(Stmt q, Stmt::Prepare(db, sql));
  AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
  return row ? q.Int(0) : 0;
}

}  // namespace aibo::storage::detail
