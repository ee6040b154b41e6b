#include "storage/detail/writer.h"

#include <algorithm>
#include <future>
#include <map>
#include <utility>

#include "storage/detail/schema.h"

namespace aibo::storage::detail {
namespace {

constexpr const char* kInsertLog =
    "INSERT INTO log(seq, kind, episode, step, time_us, raw, transition, previous, "
    "state, "
    "reward, reward_kind, final, action, source, probabilities, outcome, target, "
    "anchor_seq, payload) "
    "VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, "
    "?18, ?19)";
struct EpisodeTouch {
  uint64_t last_seq = 0;
  uint64_t transitions = 0;
};

}  // namespace

Writer::Writer(std::unique_ptr<Db> db, WriterOptions options, uint64_t committed_seq)
    : options_(std::move(options)),
      db_(std::move(db)),
      last_seq_(committed_seq),
      committed_seq_(committed_seq) {}

StatusOr<std::unique_ptr<Writer>> Writer::Start(std::unique_ptr<Db> db,
                                                WriterOptions options,
                                                uint64_t committed_seq) {
  std::unique_ptr<Writer> w(new Writer(std::move(db), std::move(options), committed_seq));
  Db* const conn = w->db_.get();
  Statements& stmts = w->stmts_;
  AIBO_ASSIGN_OR_RETURN(stmts.insert_log, Stmt::Prepare(conn, kInsertLog));
  AIBO_ASSIGN_OR_RETURN(
      stmts.open_episode,
      Stmt::Prepare(
          conn,
          "INSERT INTO episodes(id, start_us, mode, config_hash, first_seq, "
          "last_seq) VALUES(?1, ?2, ?3, ?4, ?5, ?5) ON CONFLICT(id) DO NOTHING"));
  AIBO_ASSIGN_OR_RETURN(
      stmts.touch_episode,
      Stmt::Prepare(conn,
                    "UPDATE episodes SET last_seq = ?2, transitions = transitions + ?3 "
                    "WHERE id = ?1"));
  AIBO_ASSIGN_OR_RETURN(
      stmts.end_episode,
      Stmt::Prepare(conn, "UPDATE episodes SET end_us = ?2, outcome = ?3 WHERE id = ?1"));
  AIBO_ASSIGN_OR_RETURN(
      stmts.delete_episode,
      Stmt::Prepare(conn, "UPDATE episodes SET deleted_seq = ?2 WHERE id = ?1"));
  AIBO_ASSIGN_OR_RETURN(stmts.begin, Stmt::Prepare(conn, "BEGIN IMMEDIATE"));
  AIBO_ASSIGN_OR_RETURN(stmts.commit, Stmt::Prepare(conn, "COMMIT"));
  w->thread_ = std::thread([writer = w.get()] { writer->Loop(); });
  return w;
}

Writer::~Writer() {
  {
    MutexLock lock(&mu_);
    stop_ = true;
  }
  cv_.SignalAll();
  if (thread_.joinable()) thread_.join();
}

uint64_t Writer::Append(LogRecord record, AckCallback done) {
  Status refused;
  uint64_t seq = 0;
  bool wake = false;
  {
    MutexLock lock(&mu_);
    if (!error_.ok()) {
      refused = error_;
    } else if (stop_) {
      refused = FailedPreconditionError("store " + options_.path + " is closing");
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
  if (wake) cv_.Signal();
  return seq;
}

void Writer::WriteSnapshot(Snapshot snapshot, AckCallback done) {
  auto s = std::make_unique<Snapshot>(std::move(snapshot));
  Enqueue(Item{LogRecord{}, std::move(s), nullptr, std::move(done)});
}

Status Writer::Flush() {
  std::promise<Status> p;
  std::future<Status> f = p.get_future();
  Enqueue(Item{LogRecord{}, nullptr, [] { return Status::Ok(); },
               [&p](const Status&) { p.set_value(Status::Ok()); }});
  f.wait();
  MutexLock lock(&mu_);
  return error_;
}

uint64_t Writer::last_seq() const {
  MutexLock lock(&mu_);
  return last_seq_;
}
uint64_t Writer::committed_seq() const {
  MutexLock lock(&mu_);
  return committed_seq_;
}

Status Writer::Resume() {
  (void)Flush();  // its status is the error being cleared
  MutexLock lock(&mu_);
  last_seq_ = committed_seq_;
  error_ = Status::Ok();
  return Status::Ok();
}

Status Writer::Run(std::function<Status(Db*)> task) {
  std::promise<Status> p;
  std::future<Status> f = p.get_future();
  Enqueue(Item{LogRecord{}, nullptr, [this, &task] { return task(db_.get()); },
               [&p](const Status& s) { p.set_value(s); }});
  return f.get();
}

void Writer::Enqueue(Item item) {
  bool ok = true;
  {
    MutexLock lock(&mu_);
    ok = !stop_;
    if (ok) {
      queue_.push_back(std::move(item));
      ++queued_controls_;
    }
  }
  if (!ok) {
    if (item.done)
      item.done(FailedPreconditionError("store " + options_.path + " is closing"));
    return;
  }
  cv_.Signal();
}

void Writer::Loop() {
  std::vector<Item> batch;
  while (true) {
    {
      MutexLock lock(&mu_);
      cv_.Wait(&mu_, [&]() REQUIRES(mu_) { return stop_ || !queue_.empty(); });
      if (queue_.empty()) break;  // stopping with nothing left
      if (queue_.front().is_record()) {
        const auto deadline = std::chrono::steady_clock::now() + options_.max_batch_delay;
        cv_.WaitUntil(&mu_, deadline, [&]() REQUIRES(mu_) {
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

void Writer::CommitRecords(std::vector<Item>* batch) {
  Status s;
  {
    MutexLock lock(&mu_);
    s = error_;
  }
  uint64_t last = 0;
  if (s.ok()) {
    s = stmts_.begin.Run();
    if (s.ok()) {
      s = InsertAll(*batch, &last);
      if (s.ok()) s = stmts_.commit.Run();
      if (!s.ok()) {
        (void)db_->Exec("ROLLBACK");
        s = s.WithContext("append of " + std::to_string(batch->size()) +
                          " record(s) to store " + options_.path +
                          " failed; nothing was written");
      }
    }
    MutexLock lock(&mu_);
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

Status Writer::InsertAll(const std::vector<Item>& batch, uint64_t* last) {
  std::map<uint64_t, EpisodeTouch> touched;
  pending_open_episode_ = open_episode_;
  Stmt& ins = stmts_.insert_log;
  for (const Item& item : batch) {
    const LogRecord& r = item.record;
    *last = r.seq;
    if (r.in_episode() && r.episode != pending_open_episode_) {
      Stmt& open = stmts_.open_episode;
      open.BindU(1, r.episode);
      open.Bind(2, r.time_micros);
      open.Bind(3, std::string_view(r.mode));
      open.BindU(4, options_.config_hash);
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
      Stmt& del = stmts_.delete_episode;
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
      Stmt& end = stmts_.end_episode;
      end.BindU(1, r.episode);
      end.Bind(2, r.time_micros);
      end.Bind(3, learning::OutcomeName(r.outcome));
      AIBO_RETURN_IF_ERROR(end.Run());
    }
  }
  for (const auto& [episode, t] : touched) {
    Stmt& touch = stmts_.touch_episode;
    touch.BindU(1, episode);
    touch.BindU(2, t.last_seq);
    touch.BindU(3, t.transitions);
    AIBO_RETURN_IF_ERROR(touch.Run());
  }
  return Status::Ok();
}

Status Writer::WriteSnapshotNow(Snapshot& snap) {
  if (snap.capture && snap.learner_state.empty()) {
    snap.learner_state = snap.capture();
    snap.capture = nullptr;
  }
  {
    MutexLock lock(&mu_);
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
  AIBO_RETURN_IF_ERROR(stmts_.begin.Run());
  Status s = [&]() -> Status {
    AIBO_ASSIGN_OR_RETURN(
        Stmt ins,
        Stmt::Prepare(db_.get(),
                      "INSERT INTO snapshots(covers_seq, config_hash, created_us, "
                      "learner_state, anchors) VALUES(?1, ?2, ?3, ?4, ?5)"));
    const std::string anchors = EncodeAnchors(snap.anchors);
    ins.BindU(1, snap.covers_seq);
    ins.BindU(2, snap.config_hash);
    ins.Bind(3, snap.time_micros != 0 ? snap.time_micros : options_.clock->NowMicros());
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
        Stmt prune, Stmt::Prepare(db_.get(),
                                  "DELETE FROM snapshots WHERE id NOT IN (SELECT id FROM "
                                  "snapshots ORDER BY id DESC LIMIT ?1)"));
    prune.Bind(1, static_cast<int64_t>(std::max(1, options_.keep_snapshots)));
    AIBO_RETURN_IF_ERROR(prune.Run());
    return stmts_.commit.Run();
  }();
  if (!s.ok()) (void)db_->Exec("ROLLBACK");
  return s;
}

}  // namespace aibo::storage::detail
