#include "storage/detail/schema.h"

#include <cstring>
#include <map>
#include <vector>

#include "storage/sqlite_store.h"

namespace aibo::storage::detail {
namespace {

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

template <typename T>
std::vector<T> FromBlob(std::string_view b) {
  std::vector<T> v(b.size() / sizeof(T));
  if (!v.empty()) std::memcpy(v.data(), b.data(), v.size() * sizeof(T));
  return v;
}

}  // namespace

Status Migrate(Db* db, int from) {
  AIBO_RETURN_IF_ERROR(db->Exec("BEGIN IMMEDIATE"));
  Status s;
  for (int v = from; v < kSchemaVersion && s.ok(); ++v) s = db->Exec(kMigrations[v]);
  if (s.ok()) s = db->Exec("PRAGMA user_version=" + std::to_string(kSchemaVersion));
  if (s.ok()) s = db->Exec("COMMIT");
  if (!s.ok()) {
    (void)db->Exec("ROLLBACK");
    return s.WithContext("schema migration from version " + std::to_string(from));
  }
  return Status::Ok();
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

}  // namespace aibo::storage::detail
