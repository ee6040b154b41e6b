#include "storage/detail/reads.h"

#include <cstring>
#include <type_traits>
#include <utility>

#include "storage/detail/schema.h"

namespace aibo::storage::detail {
namespace {

constexpr const char* kSelectLog =
    "SELECT seq, kind, episode, step, time_us, raw, transition, previous, state, reward, "
    "reward_kind, final, action, source, probabilities, outcome, target, anchor_seq, "
    "payload FROM log WHERE seq > ?1 ORDER BY seq";

learning::Outcome OutcomeFromText(const std::string& s) {
  if (s == "success") return learning::Outcome::kSuccess;
  if (s == "failure") return learning::Outcome::kFailure;
  if (s == "aborted") return learning::Outcome::kAborted;
  return learning::Outcome::kNone;
}

}  // namespace

StatusOr<std::shared_ptr<Db>> Reads::Open() const {
  if (pinned_ != nullptr) return std::shared_ptr<Db>(pinned_, [](Db*) {});
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<Db> db,
                        Db::Open(path_, SQLITE_OPEN_READONLY, busy_timeout_ms_));
  return std::shared_ptr<Db>(std::move(db));
}

StatusOr<std::vector<StoredConfig>> Reads::Configs() const {
  AIBO_ASSIGN_OR_RETURN(std::shared_ptr<Db> db, Open());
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

Status Reads::ReadLog(uint64_t after_seq,
                      const std::function<Status(const LogRecord&)>& fn) const {
  AIBO_ASSIGN_OR_RETURN(std::shared_ptr<Db> db, Open());
  if (pinned_ == nullptr) AIBO_RETURN_IF_ERROR(db->Exec("BEGIN"));  // else it is in one
  AIBO_ASSIGN_OR_RETURN(Stmt q, Stmt::Prepare(db.get(), kSelectLog));
  q.BindU(1, after_seq);
  LogRecord r;
  while (true) {
    AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    r.damage.clear();
    // A field that does not decode is named in r.damage, never cast or
    // truncated into a value the record did not hold; recovery decides.
    auto decoded = [&r](auto result, auto* field) {
      if (result.ok()) {
        *field = *result;
        return;
      }
      *field = {};  // not the previous row's value
      if (r.damage.empty()) r.damage = result.status().message();
    };
    auto blob = [&r](std::string_view bytes, auto* out, const char* field) {
      using T = typename std::remove_pointer_t<decltype(out)>::value_type;
      out->resize(bytes.size() / sizeof(T));
      if (!out->empty()) std::memcpy(out->data(), bytes.data(), out->size() * sizeof(T));
      if (bytes.size() % sizeof(T) != 0 && r.damage.empty()) {
        r.damage = std::string(field) + " blob of " + std::to_string(bytes.size()) +
                   " bytes is not a whole number of " + std::to_string(sizeof(T)) +
                   "-byte values";
      }
    };
    r.seq = q.UInt(0);
    decoded(RecordKindFromInt(q.Int(1)), &r.kind);
    r.episode = q.UInt(2);
    r.step = static_cast<uint32_t>(q.Int(3));
    r.time_micros = q.Int(4);
    blob(q.Blob(5), &r.raw, "raw");
    r.transition = q.Int(6) != 0;
    r.previous = q.UInt(7);
    r.state = q.UInt(8);
    r.reward = q.Double(9);
    decoded(RecordRewardKindFromInt(q.Int(10)), &r.reward_kind);
    r.final = q.Int(11) != 0;
    decoded(RecordActionFromInt(q.Int(12)), &r.action);
    decoded(RecordSourceFromInt(q.Int(13)), &r.source);
    blob(q.Blob(14), &r.probabilities, "probabilities");
    decoded(RecordOutcomeFromInt(q.Int(15)), &r.outcome);
    r.target = q.UInt(16);
    r.anchor_seq = q.UInt(17);
    r.payload = q.Text(18);
    AIBO_RETURN_IF_ERROR(fn(r));
  }
  return Status::Ok();
}

StatusOr<uint64_t> Reads::CountRecords(uint64_t after_seq) const {
  AIBO_ASSIGN_OR_RETURN(std::shared_ptr<Db> db, Open());
  AIBO_ASSIGN_OR_RETURN(
      Stmt q, Stmt::Prepare(db.get(), "SELECT COUNT(*) FROM log WHERE seq > ?1"));
  q.BindU(1, after_seq);
  AIBO_ASSIGN_OR_RETURN(bool row, q.Step());
  return row ? q.UInt(0) : 0;
}

StatusOr<std::optional<Snapshot>> Reads::LatestSnapshot(uint64_t config_hash,
                                                        uint64_t min_seq) const {
  AIBO_ASSIGN_OR_RETURN(std::shared_ptr<Db> db, Open());
  AIBO_ASSIGN_OR_RETURN(
      Stmt q,
      Stmt::Prepare(db.get(),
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

StatusOr<std::vector<Snapshot>> Reads::ListSnapshots() const {
  AIBO_ASSIGN_OR_RETURN(std::shared_ptr<Db> db, Open());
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

StatusOr<std::vector<EpisodeInfo>> Reads::Episodes() const {
  AIBO_ASSIGN_OR_RETURN(std::shared_ptr<Db> db, Open());
  AIBO_ASSIGN_OR_RETURN(
      Stmt q, Stmt::Prepare(db.get(),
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

StatusOr<std::vector<learning::RewardEntry>> Reads::RewardEntries() const {
  AIBO_ASSIGN_OR_RETURN(std::shared_ptr<Db> db, Open());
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

}  // namespace aibo::storage::detail
