#include "storage/sqlite_store.h"

#include <sys/stat.h>

#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "storage/config_codec.h"
#include "storage/detail/lock_file.h"
#include "storage/detail/sqlite.h"

namespace aibo::storage {
namespace {

using detail::Db;
using detail::Stmt;

// Migration i brings a database from user_version i to i + 1.
const char* const kMigrations[kSchemaVersion] = {
    R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE configs(
  hash INTEGER PRIMARY KEY,
  text TEXT NOT NULL,
  first_seq INTEGER NOT NULL,
  created_us INTEGER NOT NULL);
CREATE TABLE episodes(
  id INTEGER PRIMARY KEY,
  start_us INTEGER NOT NULL,
  end_us INTEGER,
  outcome TEXT,
  mode TEXT NOT NULL DEFAULT '',
  config_hash INTEGER NOT NULL REFERENCES configs(hash),
  first_seq INTEGER NOT NULL,
  last_seq INTEGER NOT NULL,
  transitions INTEGER NOT NULL DEFAULT 0,
  deleted_seq INTEGER);
CREATE TABLE log(
  seq INTEGER PRIMARY KEY,
  kind INTEGER NOT NULL,
  episode INTEGER NOT NULL,
  step INTEGER NOT NULL,
  time_us INTEGER NOT NULL,
  raw BLOB,
  transition INTEGER NOT NULL DEFAULT 0,
  previous INTEGER,
  state INTEGER,
  reward REAL,
  reward_kind INTEGER,
  final INTEGER NOT NULL DEFAULT 0,
  action INTEGER,
  source INTEGER,
  probabilities BLOB,
  outcome INTEGER,
  target INTEGER,
  anchor_seq INTEGER);
CREATE INDEX log_episode ON log(episode);
CREATE TABLE snapshots(
  id INTEGER PRIMARY KEY,
  covers_seq INTEGER NOT NULL,
  config_hash INTEGER NOT NULL REFERENCES configs(hash),
  created_us INTEGER NOT NULL,
  learner_state BLOB NOT NULL,
  anchors BLOB NOT NULL);
CREATE TABLE reward_entries(
  id INTEGER PRIMARY KEY,
  kind TEXT NOT NULL,
  keyed_on_transition INTEGER NOT NULL,
  state INTEGER NOT NULL,
  previous INTEGER,
  action INTEGER,
  remote_control INTEGER NOT NULL,
  positive INTEGER NOT NULL,
  negative INTEGER NOT NULL,
  origin_seq INTEGER,
  snapshot_id INTEGER NOT NULL REFERENCES snapshots(id) ON DELETE CASCADE);
CREATE VIEW transitions AS
  SELECT seq, episode, step, time_us, raw, previous, state, action, source, reward,
         reward_kind, final
  FROM log WHERE kind = 1 AND transition = 1;
)sql",
    // 2: parameter changes and dreams carry their settings as text.
    R"sql(
ALTER TABLE log ADD COLUMN payload TEXT;
)sql",
};

constexpr const char* kInsertLog =
    "INSERT INTO log(seq, kind, episode, step, time_us, raw, transition, previous, "
    "state, "
    "reward, reward_kind, final, action, source, probabilities, outcome, target, "
    "anchor_seq, payload) "
    "VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, "
    "?18, ?19)";
constexpr const char* kSelectLog =
    "SELECT seq, kind, episode, step, time_us, raw, transition, previous, state, reward, "
    "reward_kind, final, action, source, probabilities, outcome, target, anchor_seq, "
    "payload FROM log WHERE seq > ?1 ORDER BY seq";

int64_t SystemMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

template <typename T>
std::vector<T> FromBlob(std::string_view b) {
  std::vector<T> v(b.size() / sizeof(T));
  if (!v.empty()) std::memcpy(v.data(), b.data(), v.size() * sizeof(T));
  return v;
}

std::string EncodeAnchors(const std::unordered_map<uint64_t, uint64_t>& anchors) {
  std::string out;
  std::map<uint64_t, uint64_t> sorted(anchors.begin(), anchors.end());
  for (const auto& [id, seq] : sorted) {
    out.append(reinterpret_cast<const char*>(&id), sizeof id);
    out.append(reinterpret_cast<const char*>(&seq), sizeof seq);
  }
  return out;
}

std::unordered_map<uint64_t, uint64_t> DecodeAnchors(std::string_view b) {
  std::unordered_map<uint64_t, uint64_t> out;
  std::vector<uint64_t> v = FromBlob<uint64_t>(b);
  for (size_t i = 0; i + 1 < v.size(); i += 2) out[v[i]] = v[i + 1];
  return out;
}

learning::Outcome OutcomeFromText(const std::string& s) {
  if (s == "success") return learning::Outcome::kSuccess;
  if (s == "failure") return learning::Outcome::kFailure;
  if (s == "aborted") return learning::Outcome::kAborted;
  return learning::Outcome::kNone;
}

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

class SqliteStoreImpl final : public Store {
 public:
  SqliteStoreImpl(std::string path, learning::LearnerConfig config, StoreOptions options)
      : path_(std::move(path)), config_(std::move(config)), options_(options) {}

  ~SqliteStoreImpl() override {
    {
      std::lock_guard<std::mutex> lk(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    if (writer_.joinable()) writer_.join();
    stmts_.reset();
    db_.reset();
  }

  Status Init(std::unique_ptr<detail::LockFile> lock) {
    lock_ = std::move(lock);
    struct stat st {};
    const bool exists = ::stat(path_.c_str(), &st) == 0;
    if (exists) AIBO_RETURN_IF_ERROR(PrecheckFile(path_));
    int version = 0;
    std::string stored_text;
    if (exists) {
      // A read-only connection for the checks: it never writes, and closing it
      // never checkpoints a leftover WAL into a file that turned out damaged.
      AIBO_ASSIGN_OR_RETURN(
          std::unique_ptr<Db> check,
          Db::Open(path_, SQLITE_OPEN_READONLY, options_.busy_timeout_ms));
      AIBO_ASSIGN_OR_RETURN(version, QueryInt(check.get(), "PRAGMA user_version"));
      if (version > kSchemaVersion) {
        return FailedPreconditionError(
            "database " + path_ + " has schema version " + std::to_string(version) +
            ", newer than this build's " + std::to_string(kSchemaVersion) +
            "; refusing to open it (use a newer aibod)");
      }
      if (options_.check_integrity) {
        AIBO_ASSIGN_OR_RETURN(Stmt q, Stmt::Prepare(check.get(), "PRAGMA quick_check"));
        AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
        const std::string verdict = row ? q.Text(0) : "no result";
        if (verdict != "ok") {
          return DataLossError("database " + path_ +
                               " failed its integrity check: " + verdict);
        }
      }
      if (version >= 1) {
        AIBO_ASSIGN_OR_RETURN(stored_text, CurrentConfigText(check.get()));
      }
    }
    const std::string text = EncodeConfig(config_);
    hash_ = ConfigTextHash(text);
    if (!stored_text.empty() && stored_text != text) {
      ConfigDiff diff = DiffConfigs(stored_text, text);
      if (!diff.rederivable) {
        return FailedPreconditionError(
            "store " + path_ + " cannot be opened with this learner configuration: " +
            diff.message + "; the log cannot be re-derived across that change");
      }
      config_changed_ = true;
    }

    const int flags = SQLITE_OPEN_READWRITE | (exists ? 0 : SQLITE_OPEN_CREATE);
    AIBO_ASSIGN_OR_RETURN(db_, Db::Open(path_, flags, options_.busy_timeout_ms));
    AIBO_RETURN_IF_ERROR(db_->Exec("PRAGMA journal_mode=WAL"));
    AIBO_RETURN_IF_ERROR(db_->Exec(options_.durable ? "PRAGMA synchronous=FULL"
                                                    : "PRAGMA synchronous=NORMAL"));
    AIBO_RETURN_IF_ERROR(db_->Exec("PRAGMA foreign_keys=ON"));
    if (version < kSchemaVersion) AIBO_RETURN_IF_ERROR(Migrate(version));
    if (options_.page_limit > 0)
      AIBO_RETURN_IF_ERROR(ApplyPageLimit(options_.page_limit));

    AIBO_ASSIGN_OR_RETURN(int64_t max_seq,
                          QueryInt(db_.get(), "SELECT IFNULL(MAX(seq), 0) FROM log"));
    last_seq_ = committed_seq_ = static_cast<uint64_t>(max_seq);
    if (stored_text != text) AIBO_RETURN_IF_ERROR(ActivateConfig(text));

    stmts_ = std::make_unique<Statements>();
    AIBO_ASSIGN_OR_RETURN(stmts_->insert_log, Stmt::Prepare(db_.get(), kInsertLog));
    AIBO_ASSIGN_OR_RETURN(
        stmts_->open_episode,
        Stmt::Prepare(
            db_.get(),
            "INSERT INTO episodes(id, start_us, mode, config_hash, first_seq, "
            "last_seq) VALUES(?1, ?2, ?3, ?4, ?5, ?5) ON CONFLICT(id) DO NOTHING"));
    AIBO_ASSIGN_OR_RETURN(
        stmts_->touch_episode,
        Stmt::Prepare(db_.get(),
                      "UPDATE episodes SET last_seq = ?2, transitions = transitions + ?3 "
                      "WHERE id = ?1"));
    AIBO_ASSIGN_OR_RETURN(
        stmts_->end_episode,
        Stmt::Prepare(db_.get(),
                      "UPDATE episodes SET end_us = ?2, outcome = ?3 WHERE id = ?1"));
    AIBO_ASSIGN_OR_RETURN(
        stmts_->delete_episode,
        Stmt::Prepare(db_.get(), "UPDATE episodes SET deleted_seq = ?2 WHERE id = ?1"));
    AIBO_ASSIGN_OR_RETURN(stmts_->begin, Stmt::Prepare(db_.get(), "BEGIN IMMEDIATE"));
    AIBO_ASSIGN_OR_RETURN(stmts_->commit, Stmt::Prepare(db_.get(), "COMMIT"));
    writer_ = std::thread([this] { WriterLoop(); });
    return Status::Ok();
  }

  const learning::LearnerConfig& config() const override { return config_; }
  uint64_t config_hash() const override { return hash_; }
  bool config_changed() const override { return config_changed_; }

  StatusOr<std::vector<StoredConfig>> Configs() const override {
    AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> db, Reader());
    AIBO_ASSIGN_OR_RETURN(
        Stmt q, Stmt::Prepare(db.get(),
                              "SELECT hash, text, first_seq, created_us FROM configs "
                              "ORDER BY first_seq, created_us"));
    std::vector<StoredConfig> out;
    while (true) {
      AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
      if (!row) break;
      out.push_back(StoredConfig{q.UInt(0), q.Text(1), q.UInt(2), q.Int(3)});
    }
    return out;
  }

  uint64_t Append(LogRecord record, AckCallback done) override {
    Status refused;
    uint64_t seq = 0;
    bool wake = false;
    {
      std::lock_guard<std::mutex> lk(mu_);
      if (!error_.ok()) {
        refused = error_;
      } else if (stop_) {
        refused = FailedPreconditionError("store " + path_ + " is closing");
      } else {
        seq = record.seq = ++last_seq_;
        queue_.push_back(Item{std::move(record), nullptr, nullptr, std::move(done)});
        ++queued_records_;
        wake = queued_records_ == 1 || queued_records_ >= options_.max_batch_records;
      }
    }
    if (seq == 0) {
      if (done) done(refused);
      return 0;
    }
    if (wake) cv_.notify_one();
    return seq;
  }

  void WriteSnapshot(Snapshot snapshot, AckCallback done) override {
    auto s = std::make_unique<Snapshot>(std::move(snapshot));
    Enqueue(Item{LogRecord{}, std::move(s), nullptr, std::move(done)});
  }

  Status Flush() override {
    std::promise<Status> p;
    std::future<Status> f = p.get_future();
    Enqueue(Item{LogRecord{}, nullptr, [] { return Status::Ok(); },
                 [&p](const Status&) { p.set_value(Status::Ok()); }});
    f.wait();
    std::lock_guard<std::mutex> lk(mu_);
    return error_;
  }

  uint64_t last_seq() const override {
    std::lock_guard<std::mutex> lk(mu_);
    return last_seq_;
  }
  uint64_t committed_seq() const override {
    std::lock_guard<std::mutex> lk(mu_);
    return committed_seq_;
  }

  Status Resume() override {
    (void)Flush();  // its status is the error being cleared
    std::lock_guard<std::mutex> lk(mu_);
    last_seq_ = committed_seq_;
    error_ = Status::Ok();
    return Status::Ok();
  }

  Status SetPageLimit(uint64_t pages) override {
    std::promise<Status> p;
    std::future<Status> f = p.get_future();
    Status result;
    Enqueue(Item{LogRecord{}, nullptr,
                 [this, pages, &result] {
                   result = ApplyPageLimit(pages);
                   return result;
                 },
                 [&p](const Status& s) { p.set_value(s); }});
    return f.get();
  }

  Status ReadLog(uint64_t after_seq,
                 const std::function<Status(const LogRecord&)>& fn) const override {
    AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> db, Reader());
    // One read transaction, so the whole pass sees one state of the log.
    AIBO_RETURN_IF_ERROR(db->Exec("BEGIN"));
    AIBO_ASSIGN_OR_RETURN(Stmt q, Stmt::Prepare(db.get(), kSelectLog));
    q.BindU(1, after_seq);
    LogRecord r;
    while (true) {
      AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
      if (!row) break;
      r.seq = q.UInt(0);
      r.kind = static_cast<RecordKind>(q.Int(1));
      r.episode = q.UInt(2);
      r.step = static_cast<uint32_t>(q.Int(3));
      r.time_micros = q.Int(4);
      std::string_view raw = q.Blob(5);
      r.raw.resize(raw.size() / sizeof(double));
      if (!raw.empty())
        std::memcpy(r.raw.data(), raw.data(), r.raw.size() * sizeof(double));
      r.transition = q.Int(6) != 0;
      r.previous = q.UInt(7);
      r.state = q.UInt(8);
      r.reward = q.Double(9);
      r.reward_kind = static_cast<learning::RewardKind>(q.Int(10));
      r.final = q.Int(11) != 0;
      r.action = static_cast<learning::ActionId>(q.Int(12));
      r.source = static_cast<learning::ActionSource>(q.Int(13));
      std::string_view probs = q.Blob(14);
      r.probabilities.resize(probs.size() / sizeof(float));
      if (!probs.empty()) {
        std::memcpy(r.probabilities.data(), probs.data(),
                    r.probabilities.size() * sizeof(float));
      }
      r.outcome = static_cast<learning::Outcome>(q.Int(15));
      r.target = q.UInt(16);
      r.anchor_seq = q.UInt(17);
      r.payload = q.Text(18);
      AIBO_RETURN_IF_ERROR(fn(r));
    }
    return Status::Ok();
  }

  StatusOr<uint64_t> CountRecords(uint64_t after_seq) const override {
    AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> db, Reader());
    AIBO_ASSIGN_OR_RETURN(
        Stmt q, Stmt::Prepare(db.get(), "SELECT COUNT(*) FROM log WHERE seq > ?1"));
    q.BindU(1, after_seq);
    AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
    return row ? q.UInt(0) : 0;
  }

  StatusOr<std::optional<Snapshot>> LatestSnapshot(uint64_t config_hash,
                                                   uint64_t min_seq) const override {
    AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> db, Reader());
    AIBO_ASSIGN_OR_RETURN(
        Stmt q, Stmt::Prepare(
                    db.get(),
                    "SELECT id, covers_seq, config_hash, created_us, learner_state, "
                    "anchors FROM snapshots WHERE config_hash = ?1 AND covers_seq >= ?2 "
                    "ORDER BY covers_seq DESC, id DESC LIMIT 1"));
    q.BindU(1, config_hash);
    q.BindU(2, min_seq);
    AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) return std::optional<Snapshot>();
    Snapshot s;
    s.id = q.UInt(0);
    s.covers_seq = q.UInt(1);
    s.config_hash = q.UInt(2);
    s.time_micros = q.Int(3);
    s.learner_state = std::string(q.Blob(4));
    s.anchors = DecodeAnchors(q.Blob(5));
    return std::optional<Snapshot>(std::move(s));
  }

  StatusOr<std::vector<Snapshot>> ListSnapshots() const override {
    AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> db, Reader());
    AIBO_ASSIGN_OR_RETURN(
        Stmt q, Stmt::Prepare(db.get(),
                              "SELECT id, covers_seq, config_hash, created_us, "
                              "length(learner_state) FROM snapshots ORDER BY id"));
    std::vector<Snapshot> out;
    while (true) {
      AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
      if (!row) break;
      Snapshot s;
      s.id = q.UInt(0);
      s.covers_seq = q.UInt(1);
      s.config_hash = q.UInt(2);
      s.time_micros = q.Int(3);
      out.push_back(std::move(s));
    }
    return out;
  }

  StatusOr<std::vector<EpisodeInfo>> Episodes() const override {
    AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> db, Reader());
    AIBO_ASSIGN_OR_RETURN(
        Stmt q,
        Stmt::Prepare(db.get(),
                      "SELECT id, start_us, end_us, outcome, mode, config_hash, "
                      "first_seq, last_seq, transitions, deleted_seq FROM episodes "
                      "ORDER BY id"));
    std::vector<EpisodeInfo> out;
    while (true) {
      AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
      if (!row) break;
      EpisodeInfo e;
      e.id = q.UInt(0);
      e.start_micros = q.Int(1);
      e.finished = !q.IsNull(2);
      e.end_micros = q.Int(2);
      e.outcome = OutcomeFromText(q.Text(3));
      e.mode = q.Text(4);
      e.config_hash = q.UInt(5);
      e.first_seq = q.UInt(6);
      e.last_seq = q.UInt(7);
      e.transitions = q.UInt(8);
      e.deleted = !q.IsNull(9);
      e.deleted_seq = q.UInt(9);
      out.push_back(std::move(e));
    }
    return out;
  }

  StatusOr<std::vector<learning::RewardEntry>> RewardEntries() const override {
    AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> db, Reader());
    AIBO_ASSIGN_OR_RETURN(
        Stmt q,
        Stmt::Prepare(db.get(),
                      "SELECT id, kind, keyed_on_transition, state, previous, action, "
                      "remote_control, positive, negative FROM reward_entries "
                      "ORDER BY id"));
    std::vector<learning::RewardEntry> out;
    while (true) {
      AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
      if (!row) break;
      learning::RewardEntry e;
      e.id = q.UInt(0);
      const std::string kind = q.Text(1);
      for (auto k :
           {learning::RewardKind::kRemoteControl, learning::RewardKind::kPositiveFinal,
            learning::RewardKind::kNegativeFinal}) {
        if (learning::RewardKindName(k) == kind) e.kind = k;
      }
      e.keyed_on_transition = q.Int(2) != 0;
      e.key.state = q.UInt(3);
      e.key.has_previous = !q.IsNull(4);
      e.key.previous = q.UInt(4);
      e.key.action = q.IsNull(5) ? -1 : static_cast<int>(q.Int(5));
      e.remote_control = static_cast<uint32_t>(q.Int(6));
      e.positive = static_cast<uint32_t>(q.Int(7));
      e.negative = static_cast<uint32_t>(q.Int(8));
      out.push_back(e);
    }
    return out;
  }

 private:
  struct Item {
    LogRecord record;
    std::unique_ptr<Snapshot> snapshot;  // set for a snapshot
    std::function<Status()> task;        // set for work on the write connection
    AckCallback done;
    bool is_record() const { return snapshot == nullptr && task == nullptr; }
  };

  struct Statements {
    Stmt insert_log, open_episode, touch_episode, end_episode, delete_episode, begin,
        commit;
  };

  struct EpisodeTouch {
    uint64_t last_seq = 0;
    uint64_t transitions = 0;
  };

  void Enqueue(Item item) {
    bool ok = true;
    {
      std::lock_guard<std::mutex> lk(mu_);
      ok = !stop_;
      if (ok) {
        queue_.push_back(std::move(item));
        ++queued_controls_;
      }
    }
    if (!ok) {
      if (item.done) item.done(FailedPreconditionError("store " + path_ + " is closing"));
      return;
    }
    cv_.notify_one();
  }

  StatusOr<std::unique_ptr<Db>> Reader() const {
    return Db::Open(path_, SQLITE_OPEN_READONLY, options_.busy_timeout_ms);
  }

  static StatusOr<int64_t> QueryInt(Db* db, const char* sql) {
    AIBO_ASSIGN_OR_RETURN(Stmt q, Stmt::Prepare(db, sql));
    AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
    return row ? q.Int(0) : 0;
  }

  static StatusOr<std::string> CurrentConfigText(Db* db) {
    AIBO_ASSIGN_OR_RETURN(Stmt q,
                          Stmt::Prepare(db,
                                        "SELECT c.text FROM meta m JOIN configs c ON "
                                        "c.hash = CAST(m.value AS INTEGER) WHERE "
                                        "m.key = 'current_config'"));
    AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
    return row ? q.Text(0) : std::string();
  }

  Status Migrate(int from) {
    AIBO_RETURN_IF_ERROR(db_->Exec("BEGIN IMMEDIATE"));
    Status s;
    for (int v = from; v < kSchemaVersion && s.ok(); ++v) s = db_->Exec(kMigrations[v]);
    if (s.ok()) s = db_->Exec("PRAGMA user_version=" + std::to_string(kSchemaVersion));
    if (s.ok()) s = db_->Exec("COMMIT");
    if (!s.ok()) {
      (void)db_->Exec("ROLLBACK");
      return s.WithContext("schema migration from version " + std::to_string(from));
    }
    return Status::Ok();
  }

  Status ActivateConfig(const std::string& text) {
    AIBO_RETURN_IF_ERROR(db_->Exec("BEGIN IMMEDIATE"));
    Status s;
    {
      auto ins = Stmt::Prepare(db_.get(),
                               "INSERT INTO configs(hash, text, first_seq, created_us) "
                               "VALUES(?1, ?2, ?3, ?4) ON CONFLICT(hash) DO NOTHING");
      s = ins.status();
      if (s.ok()) {
        ins->BindU(1, hash_);
        ins->Bind(2, std::string_view(text));
        ins->BindU(3, committed_seq_ + 1);
        ins->Bind(4, Now());
        s = ins->Run();
      }
    }
    if (s.ok()) {
      auto up = Stmt::Prepare(db_.get(),
                              "INSERT INTO meta(key, value) VALUES('current_config', ?1) "
                              "ON CONFLICT(key) DO UPDATE SET value = excluded.value");
      s = up.status();
      const std::string h = std::to_string(static_cast<int64_t>(hash_));
      if (s.ok()) {
        up->Bind(1, std::string_view(h));
        s = up->Run();
      }
    }
    if (s.ok()) s = db_->Exec("COMMIT");
    if (!s.ok()) (void)db_->Exec("ROLLBACK");
    return s;
  }

  Status ApplyPageLimit(uint64_t pages) {
    // max_page_count never goes below the current size, so a limit is honest.
    return db_->Exec("PRAGMA max_page_count=" +
                     std::to_string(pages == 0 ? 4294967294ull : pages));
  }

  int64_t Now() const {
    return options_.clock ? options_.clock->NowMicros() : SystemMicros();
  }

  void WriterLoop() {
    std::vector<Item> batch;
    while (true) {
      {
        std::unique_lock<std::mutex> lk(mu_);
        cv_.wait(lk, [&] { return stop_ || !queue_.empty(); });
        if (queue_.empty()) break;  // stopping with nothing left
        if (queue_.front().is_record()) {
          const auto deadline =
              std::chrono::steady_clock::now() + options_.max_batch_delay;
          cv_.wait_until(lk, deadline, [&] {
            return stop_ || queued_records_ >= options_.max_batch_records ||
                   queued_controls_ > 0;
          });
        }
        batch.clear();
        if (!queue_.front().is_record()) {
          batch.push_back(std::move(queue_.front()));
          queue_.pop_front();
          --queued_controls_;
        } else {
          while (!queue_.empty() && queue_.front().is_record() &&
                 batch.size() < options_.max_batch_records) {
            batch.push_back(std::move(queue_.front()));
            queue_.pop_front();
            --queued_records_;
          }
        }
      }
      if (batch.front().is_record()) {
        CommitRecords(&batch);
      } else if (batch.front().snapshot) {
        Status s = WriteSnapshotNow(*batch.front().snapshot);
        if (batch.front().done) batch.front().done(s);
      } else {
        Status s = batch.front().task();
        if (batch.front().done) batch.front().done(s);
      }
    }
  }

  void CommitRecords(std::vector<Item>* batch) {
    Status s;
    {
      std::lock_guard<std::mutex> lk(mu_);
      s = error_;
    }
    uint64_t last = 0;
    if (s.ok()) {
      s = stmts_->begin.Run();
      if (s.ok()) {
        s = InsertAll(*batch, &last);
        if (s.ok()) s = stmts_->commit.Run();
        if (!s.ok()) {
          (void)db_->Exec("ROLLBACK");
          s = s.WithContext("append of " + std::to_string(batch->size()) +
                            " record(s) to store " + path_ +
                            " failed; nothing was written");
        }
      }
      std::lock_guard<std::mutex> lk(mu_);
      if (s.ok()) {
        committed_seq_ = last;
        open_episode_ = pending_open_episode_;
      } else {
        error_ = s;
      }
    }
    for (Item& item : *batch) {
      if (item.done) item.done(s);
    }
  }

  Status InsertAll(const std::vector<Item>& batch, uint64_t* last) {
    std::map<uint64_t, EpisodeTouch> touched;
    pending_open_episode_ = open_episode_;
    Stmt& ins = stmts_->insert_log;
    for (const Item& item : batch) {
      const LogRecord& r = item.record;
      *last = r.seq;
      if (r.in_episode() && r.episode != pending_open_episode_) {
        Stmt& open = stmts_->open_episode;
        open.BindU(1, r.episode);
        open.Bind(2, r.time_micros);
        open.Bind(3, std::string_view(r.mode));
        open.BindU(4, hash_);
        open.BindU(5, r.seq);
        AIBO_RETURN_IF_ERROR(open.Run());
        pending_open_episode_ = r.episode;
      }
      ins.BindU(1, r.seq);
      ins.Bind(2, static_cast<int64_t>(r.kind));
      ins.BindU(3, r.episode);
      ins.Bind(4, static_cast<int64_t>(r.step));
      ins.Bind(5, r.time_micros);
      if (r.kind == RecordKind::kFrame) {
        ins.BindBlob(6, r.raw.data(), r.raw.size() * sizeof(double));
        ins.BindU(8, r.previous);
        ins.BindU(9, r.state);
        ins.Bind(10, r.reward);
        ins.Bind(11, static_cast<int64_t>(r.reward_kind));
      }
      ins.Bind(7, static_cast<int64_t>(r.transition));
      ins.Bind(12, static_cast<int64_t>(r.final));
      if (r.kind == RecordKind::kAct || (r.kind == RecordKind::kFrame && r.transition)) {
        ins.Bind(13, static_cast<int64_t>(r.action));
        ins.Bind(14, static_cast<int64_t>(r.source));
      }
      if (!r.probabilities.empty()) {
        ins.BindBlob(15, r.probabilities.data(), r.probabilities.size() * sizeof(float));
      }
      if (r.outcome != learning::Outcome::kNone)
        ins.Bind(16, static_cast<int64_t>(r.outcome));
      if (r.target != 0) ins.BindU(17, r.target);
      if (r.anchor_seq != 0) ins.BindU(18, r.anchor_seq);
      if (!r.payload.empty()) ins.Bind(19, std::string_view(r.payload));
      AIBO_RETURN_IF_ERROR(ins.Run());

      if (r.kind == RecordKind::kDeleteEpisode) {
        Stmt& del = stmts_->delete_episode;
        del.BindU(1, r.target);
        del.BindU(2, r.seq);
        AIBO_RETURN_IF_ERROR(del.Run());
        continue;
      }
      if (!r.in_episode()) continue;
      EpisodeTouch& t = touched[r.episode];
      t.last_seq = r.seq;
      if (r.kind == RecordKind::kFrame && r.transition) ++t.transitions;
      if (r.ends_episode()) {
        Stmt& end = stmts_->end_episode;
        end.BindU(1, r.episode);
        end.Bind(2, r.time_micros);
        end.Bind(3, learning::OutcomeName(r.outcome));
        AIBO_RETURN_IF_ERROR(end.Run());
      }
    }
    for (const auto& [episode, t] : touched) {
      Stmt& touch = stmts_->touch_episode;
      touch.BindU(1, episode);
      touch.BindU(2, t.last_seq);
      touch.BindU(3, t.transitions);
      AIBO_RETURN_IF_ERROR(touch.Run());
    }
    return Status::Ok();
  }

  Status WriteSnapshotNow(Snapshot& snap) {
    if (snap.capture && snap.learner_state.empty()) {
      snap.learner_state = snap.capture();
      snap.capture = nullptr;
    }
    {
      std::lock_guard<std::mutex> lk(mu_);
      if (!error_.ok()) {
        return FailedPreconditionError(
            "snapshot refused: the log is behind the learner after an append failure (" +
            error_.message() + ")");
      }
      if (snap.covers_seq > committed_seq_) {
        return InvalidArgumentError(
            "snapshot covers seq " + std::to_string(snap.covers_seq) + " but only " +
            std::to_string(committed_seq_) + " records are committed");
      }
    }
    AIBO_RETURN_IF_ERROR(stmts_->begin.Run());
    Status s = [&]() -> Status {
      AIBO_ASSIGN_OR_RETURN(
          Stmt ins,
          Stmt::Prepare(db_.get(),
                        "INSERT INTO snapshots(covers_seq, config_hash, created_us, "
                        "learner_state, anchors) VALUES(?1, ?2, ?3, ?4, ?5)"));
      const std::string anchors = EncodeAnchors(snap.anchors);
      ins.BindU(1, snap.covers_seq);
      ins.BindU(2, snap.config_hash);
      ins.Bind(3, snap.time_micros != 0 ? snap.time_micros : Now());
      ins.BindBlob(4, snap.learner_state.data(), snap.learner_state.size());
      ins.BindBlob(5, anchors.data(), anchors.size());
      AIBO_RETURN_IF_ERROR(ins.Run());
      const int64_t id = sqlite3_last_insert_rowid(db_->get());
      AIBO_RETURN_IF_ERROR(db_->Exec("DELETE FROM reward_entries"));
      AIBO_ASSIGN_OR_RETURN(
          Stmt rew,
          Stmt::Prepare(db_.get(),
                        "INSERT INTO reward_entries(id, kind, keyed_on_transition, "
                        "state, previous, action, remote_control, positive, negative, "
                        "origin_seq, snapshot_id) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, "
                        "?8, ?9, ?10, ?11)"));
      for (const learning::RewardEntry& e : snap.reward_entries) {
        rew.BindU(1, e.id);
        rew.Bind(2, learning::RewardKindName(e.kind));
        rew.Bind(3, static_cast<int64_t>(e.keyed_on_transition));
        rew.BindU(4, e.key.state);
        if (e.key.has_previous) rew.BindU(5, e.key.previous);
        if (e.key.action >= 0) rew.Bind(6, static_cast<int64_t>(e.key.action));
        rew.Bind(7, static_cast<int64_t>(e.remote_control));
        rew.Bind(8, static_cast<int64_t>(e.positive));
        rew.Bind(9, static_cast<int64_t>(e.negative));
        auto it = snap.anchors.find(e.id);
        if (it != snap.anchors.end()) rew.BindU(10, it->second);
        rew.Bind(11, id);
        AIBO_RETURN_IF_ERROR(rew.Run());
      }
      AIBO_ASSIGN_OR_RETURN(
          Stmt prune,
          Stmt::Prepare(db_.get(),
                        "DELETE FROM snapshots WHERE id NOT IN (SELECT id FROM "
                        "snapshots ORDER BY id DESC LIMIT ?1)"));
      prune.Bind(1, static_cast<int64_t>(std::max(1, options_.keep_snapshots)));
      AIBO_RETURN_IF_ERROR(prune.Run());
      return stmts_->commit.Run();
    }();
    if (!s.ok()) (void)db_->Exec("ROLLBACK");
    return s;
  }

  const std::string path_;
  learning::LearnerConfig config_;
  const StoreOptions options_;
  uint64_t hash_ = 0;
  bool config_changed_ = false;
  std::unique_ptr<detail::LockFile> lock_;
  std::unique_ptr<Db> db_;  // the write connection; the writer thread's after Init
  std::unique_ptr<Statements> stmts_;
  uint64_t open_episode_ = 0;          // writer thread only
  uint64_t pending_open_episode_ = 0;  // writer thread only

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Item> queue_;      // GUARDED_BY(mu_)
  size_t queued_records_ = 0;   // GUARDED_BY(mu_)
  size_t queued_controls_ = 0;  // GUARDED_BY(mu_)
  bool stop_ = false;           // GUARDED_BY(mu_)
  uint64_t last_seq_ = 0;       // GUARDED_BY(mu_)
  uint64_t committed_seq_ = 0;  // GUARDED_BY(mu_)
  Status error_;                // GUARDED_BY(mu_)
  std::thread writer_;
};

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
