#include "storage/sqlite_store.h"

#include <sys/stat.h>

#include <cstdio>
#include <utility>

#include "storage/config_codec.h"
#include "storage/detail/file_checks.h"
#include "storage/detail/lock_file.h"
#include "storage/detail/reads.h"
#include "storage/detail/schema.h"
#include "storage/detail/sqlite.h"
#include "storage/detail/writer.h"

namespace aibo::storage {
namespace {

using detail::Db;
using detail::Stmt;

const learning::SystemClock kSystemClock;

// The write connection's page cache, in KiB (SQLite's default is 2000). The
// writer appends, so the pages it keeps are seldom read again, and with the
// default its cache grew with the file: +0.56 MB of aibod's memory in the
// soak's four minutes (docs/BENCHMARKS.md). Reads open connections of their own.
constexpr int kWriteCacheKib = 256;

Status ApplyPageLimit(Db* db, uint64_t pages) {
  // max_page_count never goes below the current size, so a limit is honest.
  return db->Exec("PRAGMA max_page_count=" +
                  std::to_string(pages == 0 ? 4294967294ull : pages));
}

// Makes `text` the current config, first used by record `first_seq`.
Status ActivateConfig(Db* db, uint64_t hash, const std::string& text, uint64_t first_seq,
                      int64_t now_micros) {
  AIBO_RETURN_IF_ERROR(db->Exec("BEGIN IMMEDIATE"));
  Status s;
  {
    auto ins = Stmt::Prepare(db,
                             "INSERT INTO configs(hash, text, first_seq, created_us) "
                             "VALUES(?1, ?2, ?3, ?4) ON CONFLICT(hash) DO NOTHING");
    s = ins.status();
    if (s.ok()) {
      ins->BindU(1, hash);
      ins->Bind(2, std::string_view(text));
      ins->BindU(3, first_seq);
      ins->Bind(4, now_micros);
      s = ins->Run();
    }
  }
  if (s.ok()) {
    auto up = Stmt::Prepare(db,
                            "INSERT INTO meta(key, value) VALUES('current_config', ?1) "
                            "ON CONFLICT(key) DO UPDATE SET value = excluded.value");
    s = up.status();
    const std::string h = std::to_string(static_cast<int64_t>(hash));
    if (s.ok()) {
      up->Bind(1, std::string_view(h));
      s = up->Run();
    }
  }
  if (s.ok()) s = db->Exec("COMMIT");
  if (!s.ok()) (void)db->Exec("ROLLBACK");
  return s;
}

// The Store's read methods, through Reads: the store's and its consistent
// view's (below).
class ReadsStore : public Store {
 public:
  explicit ReadsStore(detail::Reads reads) : reads_(std::move(reads)) {}
  StatusOr<std::vector<StoredConfig>> Configs() const override {
    return reads_.Configs();
  }
  Status ReadLog(uint64_t after_seq,
                 const std::function<Status(const LogRecord&)>& fn) const override {
    return reads_.ReadLog(after_seq, fn);
  }
  StatusOr<uint64_t> CountRecords(uint64_t after_seq) const override {
    return reads_.CountRecords(after_seq);
  }
  StatusOr<std::optional<Snapshot>> LatestSnapshot(uint64_t config_hash,
                                                   uint64_t min_seq) const override {
    return reads_.LatestSnapshot(config_hash, min_seq);
  }
  StatusOr<std::vector<Snapshot>> ListSnapshots() const override {
    return reads_.ListSnapshots();
  }
  StatusOr<std::vector<EpisodeInfo>> Episodes() const override {
    return reads_.Episodes();
  }
  StatusOr<std::vector<learning::RewardEntry>> RewardEntries() const override {
    return reads_.RewardEntries();
  }

 protected:
  const detail::Reads reads_;
};

// Opening (checks, migration, config) here; writes go to the Writer, reads to
// Reads.
class SqliteStoreImpl final : public ReadsStore {
 public:
  SqliteStoreImpl(std::string path, learning::LearnerConfig config, StoreOptions options)
      : ReadsStore(detail::Reads(path, options.busy_timeout_ms)),
        path_(std::move(path)),
        config_(std::move(config)),
        options_(options),
        clock_(options.clock != nullptr ? options.clock : &kSystemClock) {}

  Status Init(std::unique_ptr<detail::LockFile> lock) {
    lock_ = std::move(lock);
    struct stat st {};
    const bool exists = ::stat(path_.c_str(), &st) == 0;
    detail::CheckedFile file;
    if (exists) {
      AIBO_ASSIGN_OR_RETURN(file, detail::CheckFile(path_, options_.busy_timeout_ms,
                                                    options_.check_integrity));
    }
    const std::string text = EncodeConfig(config_);
    hash_ = ConfigTextHash(text);
    AIBO_ASSIGN_OR_RETURN(config_changed_,
                          detail::CheckConfigChange(path_, file.config_text, text));

    // A file its owner may not write is meant to be left alone, also by root,
    // whom the kernel would let write it.
    if (exists && (st.st_mode & (S_IWUSR | S_IWGRP | S_IWOTH)) == 0) {
      char mode[8];
      std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
      read_only_ = "store " + path_ + " is read-only (mode " + mode + ")";
    }
    const int flags = !read_only_.empty()
                          ? SQLITE_OPEN_READONLY
                          : SQLITE_OPEN_READWRITE | (exists ? 0 : SQLITE_OPEN_CREATE);
    AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> db,
                          Db::Open(path_, flags, options_.busy_timeout_ms));
    if (read_only_.empty() && sqlite3_db_readonly(db->get(), "main") == 1) {
      read_only_ = "store " + path_ + " is read-only (SQLite cannot open it for writing)";
    }
    if (!read_only_.empty()) return InitReadOnly(std::move(db), file, text);
    AIBO_RETURN_IF_ERROR(db->Exec("PRAGMA journal_mode=WAL"));
    AIBO_RETURN_IF_ERROR(db->Exec(options_.durable ? "PRAGMA synchronous=FULL"
                                                   : "PRAGMA synchronous=NORMAL"));
    AIBO_RETURN_IF_ERROR(db->Exec("PRAGMA foreign_keys=ON"));
    if (file.schema_version < kSchemaVersion) {
      AIBO_RETURN_IF_ERROR(detail::Migrate(db.get(), file.schema_version));
    }
    if (options_.page_limit > 0) {
      AIBO_RETURN_IF_ERROR(ApplyPageLimit(db.get(), options_.page_limit));
    }

    AIBO_ASSIGN_OR_RETURN(
        int64_t max_seq,
        detail::QueryInt(db.get(), "SELECT IFNULL(MAX(seq), 0) FROM log"));
    const uint64_t committed = static_cast<uint64_t>(max_seq);
    if (file.config_text != text) {
      AIBO_RETURN_IF_ERROR(
          ActivateConfig(db.get(), hash_, text, committed + 1, clock_->NowMicros()));
    }

    AIBO_RETURN_IF_ERROR(
        db->Exec("PRAGMA cache_size=-" + std::to_string(kWriteCacheKib)));
    detail::WriterOptions w;
    w.path = path_;
    w.config_hash = hash_;
    w.max_batch_records = options_.max_batch_records;
    w.max_batch_delay = options_.max_batch_delay;
    w.keep_snapshots = options_.keep_snapshots;
    w.clock = clock_;
    AIBO_ASSIGN_OR_RETURN(writer_, detail::Writer::Start(std::move(db), w, committed));
    return Status::Ok();
  }

  // The rest of Init for a store that cannot be written: nothing may need
  // writing, and no writer thread starts.
  Status InitReadOnly(std::unique_ptr<Db> db, const detail::CheckedFile& file,
                      const std::string& text) {
    if (file.schema_version < kSchemaVersion) {
      return FailedPreconditionError(
          read_only_ + ": schema version " + std::to_string(file.schema_version) +
          " needs migrating to " + std::to_string(kSchemaVersion) + ", which writes it");
    }
    if (file.config_text != text) {
      return FailedPreconditionError(
          read_only_ +
          ": it was recorded under another learner config, and recording "
          "the new one writes it");
    }
    AIBO_ASSIGN_OR_RETURN(
        int64_t max_seq,
        detail::QueryInt(db.get(), "SELECT IFNULL(MAX(seq), 0) FROM log"));
    read_only_seq_ = static_cast<uint64_t>(max_seq);
    return Status::Ok();
  }

  const learning::LearnerConfig& config() const override { return config_; }
  const std::string& read_only_reason() const override { return read_only_; }
  uint64_t config_hash() const override { return hash_; }
  bool config_changed() const override { return config_changed_; }

  uint64_t Append(LogRecord record, AckCallback done) override {
    if (!writer_) {
      if (done) done(FailedPreconditionError(read_only_));
      return read_only_seq_;
    }
    return writer_->Append(std::move(record), std::move(done));
  }
  void WriteSnapshot(Snapshot snapshot, AckCallback done) override {
    if (!writer_) {
      if (done) done(FailedPreconditionError(read_only_));
      return;
    }
    writer_->WriteSnapshot(std::move(snapshot), std::move(done));
  }
  Status Flush() override { return writer_ ? writer_->Flush() : Status::Ok(); }
  uint64_t last_seq() const override {
    return writer_ ? writer_->last_seq() : read_only_seq_;
  }
  uint64_t committed_seq() const override {
    return writer_ ? writer_->committed_seq() : read_only_seq_;
  }
  Status Resume() override { return writer_ ? writer_->Resume() : Status::Ok(); }
  Status SetPageLimit(uint64_t pages) override {
    if (!writer_) return Status::Ok();  // nothing is written
    return writer_->Run([pages](Db* db) { return ApplyPageLimit(db, pages); });
  }

  Status ReadConsistent(const std::function<Status(const Store&)>& fn) const override;

 private:
  const std::string path_;
  learning::LearnerConfig config_;
  const StoreOptions options_;
  const learning::Clock* const clock_;
  uint64_t hash_ = 0;
  bool config_changed_ = false;
  std::string read_only_;       // see read_only_reason(); no writer_ when set
  uint64_t read_only_seq_ = 0;  // the last record, when read-only
  // Declared before the writer, so the lock outlives the write connection.
  std::unique_ptr<detail::LockFile> lock_;
  std::unique_ptr<detail::Writer> writer_;
};

// SqliteStoreImpl::ReadConsistent's view: the store's reads over one
// connection in a read transaction; writes refused.
class ReadView final : public ReadsStore {
 public:
  ReadView(const Store& store, Db* pinned)
      : ReadsStore(detail::Reads(pinned)), store_(store) {}

  const learning::LearnerConfig& config() const override { return store_.config(); }
  uint64_t config_hash() const override { return store_.config_hash(); }
  bool config_changed() const override { return store_.config_changed(); }
  uint64_t Append(LogRecord, AckCallback done) override {
    done(Refused());
    return 0;
  }
  void WriteSnapshot(Snapshot, AckCallback done) override { done(Refused()); }
  Status Flush() override { return Refused(); }
  uint64_t last_seq() const override { return store_.last_seq(); }
  uint64_t committed_seq() const override { return store_.committed_seq(); }
  Status Resume() override { return Refused(); }
  Status ReadConsistent(const std::function<Status(const Store&)>& fn) const override {
    return fn(*this);  // it is one already
  }
  Status SetPageLimit(uint64_t) override { return Refused(); }
  const std::string& read_only_reason() const override {
    return store_.read_only_reason();
  }

 private:
  static Status Refused() {
    return FailedPreconditionError("a consistent read of the store cannot write to it");
  }
  const Store& store_;
};

Status SqliteStoreImpl::ReadConsistent(
    const std::function<Status(const Store&)>& fn) const {
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> db,
                        Db::Open(path_, SQLITE_OPEN_READONLY, options_.busy_timeout_ms));
  // Deferred: the first read takes the snapshot every later read then sees.
  AIBO_RETURN_IF_ERROR(db->Exec("BEGIN"));
  ReadView view(*this, db.get());
  return fn(view);
}

}  // namespace

std::future<Status> Store::Append(LogRecord record, uint64_t* seq) {
  auto p = std::make_shared<std::promise<Status>>();
  std::future<Status> f = p->get_future();
  const uint64_t s =
      Append(std::move(record), [p](const Status& st) { p->set_value(st); });
  if (seq != nullptr) *seq = s;
  return f;
}

StatusOr<std::unique_ptr<Store>> SqliteStore::Open(const std::string& path,
                                                   const learning::LearnerConfig& config,
                                                   const StoreOptions& options) {
  AIBO_RETURN_IF_ERROR(learning::ValidateConfig(config));
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<detail::LockFile> lock,
                        detail::LockFile::Acquire(path + ".lock", "store " + path));
  auto store = std::make_unique<SqliteStoreImpl>(path, config, options);
  AIBO_RETURN_IF_ERROR(store->Init(std::move(lock)));
  return std::unique_ptr<Store>(std::move(store));
}

}  // namespace aibo::storage
