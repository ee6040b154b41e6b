// Strict recovery: a damaged log record stops recovery with DATA_LOSS naming
// it (seq, kind, what is wrong), and --salvage skips and counts it; a store
// that cannot be written opens read-only. Real SQLite files throughout, the
// damage written with SQLite's own C API as a bad disk or a bad tool would.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/stat.h>

#include <algorithm>
#include <string>
#include <vector>

#include "storage/recorder.h"
#include "storage/sqlite_store.h"
#include "tests/storage/test_util.h"
#include "tests/storage/world.h"

namespace aibo::storage {
namespace {

using testing::CleanReplay;
using testing::ExpectSameLearning;
using testing::FastOptions;
using testing::FileBytes;
using ::testing::HasSubstr;
using testing::ReadAll;
using testing::TestConfig;
using testing::World;

// One kind of damage: the SQL that makes it, and what the refusal must say.
struct Damage {
  const char* name;
  const char* sql;  // ?1 is bound to the seq of the damaged record
  RecordKind kind;  // the kind of record damaged
  const char* says;
};

class StrictRecoveryTest : public testing::TempDirTest {
 protected:
  std::string db() const { return Path("aibo.db"); }
  StatusOr<std::unique_ptr<Store>> OpenStore() {
    return SqliteStore::Open(db(), TestConfig(), FastOptions());
  }
  // A log of a few hundred steps and no snapshot, so recovery reads it all.
  void MakeLog() {
    auto store = OpenStore();
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    auto rec = Recorder::Create(store->get(), {});
    ASSERT_TRUE(rec.ok()) << rec.status().ToString();
    World world(7);
    for (int i = 0; i < 300; ++i) ASSERT_TRUE(world.Step(rec->get(), {}).ok());
    ASSERT_TRUE((*store)->Flush().ok());
    auto snapshots = (*store)->ListSnapshots();
    ASSERT_TRUE(snapshots.ok());
    ASSERT_TRUE(snapshots->empty());
  }
  // Runs `sql` on the closed store with ?1 = the seq of the 10th record of
  // `kind`; returns that seq.
  uint64_t Apply(const char* sql, RecordKind kind) {
    sqlite3* h = nullptr;
    EXPECT_EQ(sqlite3_open(db().c_str(), &h), SQLITE_OK);
    sqlite3_stmt* q = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(h,
                                 "SELECT seq FROM log WHERE kind = ?1 ORDER BY seq "
                                 "LIMIT 1 OFFSET 9",
                                 -1, &q, nullptr),
              SQLITE_OK);
    sqlite3_bind_int(q, 1, static_cast<int>(kind));
    EXPECT_EQ(sqlite3_step(q), SQLITE_ROW);
    const uint64_t seq = static_cast<uint64_t>(sqlite3_column_int64(q, 0));
    sqlite3_finalize(q);
    EXPECT_EQ(sqlite3_prepare_v2(h, sql, -1, &q, nullptr), SQLITE_OK)
        << sqlite3_errmsg(h);
    sqlite3_bind_int64(q, 1, static_cast<int64_t>(seq));
    EXPECT_EQ(sqlite3_step(q), SQLITE_DONE) << sqlite3_errmsg(h);
    EXPECT_EQ(sqlite3_changes(h), 1);
    sqlite3_finalize(q);
    sqlite3_close(h);
    return seq;
  }
};

// Two sensors in TestConfig: 16 bytes of doubles; NaN is 0x7FF8000000000000.
const Damage kDamages[] = {
    {"negative action id", "UPDATE log SET action = -7 WHERE seq = ?1", RecordKind::kAct,
     "action id -7 is not one of 0..23"},
    {"action id past the catalogue", "UPDATE log SET action = 100000 WHERE seq = ?1",
     RecordKind::kAct, "action id 100000 is not one of 0..23"},
    {"action id that wraps to a real one", "UPDATE log SET action = 257 WHERE seq = ?1",
     RecordKind::kAct, "action id 257"},
    {"3-byte raw blob", "UPDATE log SET raw = x'010203' WHERE seq = ?1",
     RecordKind::kFrame, "raw blob of 3 bytes"},
    {"one sensor value short", "UPDATE log SET raw = x'0000000000005940' WHERE seq = ?1",
     RecordKind::kFrame, "it holds 1 sensor values, the config has 2"},
    {"all-NaN values",
     "UPDATE log SET raw = x'000000000000F87F000000000000F87F' WHERE seq = ?1",
     RecordKind::kFrame, "sensor 'Pink_Ball' is NaN"},
    {"unknown kind", "UPDATE log SET kind = 99 WHERE seq = ?1", RecordKind::kFrame,
     "kind 99 is not one of 1..11"},
};

TEST_F(StrictRecoveryTest, EachDamagedRecordStopsRecoveryNamingItAndLosesNothing) {
  for (const Damage& d : kDamages) {
    SCOPED_TRACE(d.name);
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    MakeLog();
    const uint64_t seq = Apply(d.sql, d.kind);
    auto store = OpenStore();
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    const size_t records = ReadAll(**store).size();
    auto rec = Recorder::Create(store->get(), {});
    ASSERT_FALSE(rec.ok());
    EXPECT_EQ(rec.status().code(), StatusCode::kDataLoss);
    EXPECT_THAT(rec.status().message(),
                HasSubstr("log record " + std::to_string(seq) + " ("));
    EXPECT_THAT(rec.status().message(), HasSubstr(d.says));
    EXPECT_EQ(ReadAll(**store).size(), records);  // refused, nothing removed
  }
}

TEST_F(StrictRecoveryTest, SalvageSkipsDamagedRecordsAndCountsThem) {
  MakeLog();
  const uint64_t bad_act = Apply(kDamages[0].sql, kDamages[0].kind);
  const uint64_t bad_frame = Apply(kDamages[3].sql, kDamages[3].kind);
  auto store = OpenStore();
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  const size_t records = ReadAll(**store).size();
  RecorderOptions ro;
  ro.recover.salvage = true;
  auto rec = Recorder::Create(store->get(), {}, ro);
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  EXPECT_EQ((*rec)->recovery().salvaged, 2u);
  EXPECT_THAT((*rec)->recovery().first_salvaged,
              HasSubstr("log record " + std::to_string(std::min(bad_act, bad_frame)) +
                        " (" + (bad_act < bad_frame ? "act" : "frame")));
  EXPECT_EQ(ReadAll(**store).size(), records);  // skipped, not removed
  // A second salvage of the same log reaches the same learner.
  auto again = Recorder::Create(store->get(), {}, ro);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_EQ((*again)->learner().Fingerprint(), (*rec)->learner().Fingerprint());
}

TEST_F(StrictRecoveryTest, AnUndamagedLogRecoversExactly) {
  MakeLog();
  auto store = OpenStore();
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  auto rec = Recorder::Create(store->get(), {});
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  EXPECT_EQ((*rec)->recovery().salvaged, 0u);
  ExpectSameLearning((*rec)->learner(), *CleanReplay(**store, TestConfig()));
}

TEST_F(StrictRecoveryTest, AStoreWithoutWritePermissionOpensReadOnlyAndIsNotWritten) {
  MakeLog();
  {
    auto store = OpenStore();  // a clean close: the WAL is checkpointed
    ASSERT_TRUE(store.ok());
  }
  ASSERT_EQ(chmod(db().c_str(), 0444), 0);
  const std::string before = FileBytes(db());
  auto store = OpenStore();
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  EXPECT_THAT((*store)->read_only_reason(), HasSubstr("is read-only (mode 0444)"));
  auto rec = Recorder::Create(store->get(), {});
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  ExpectSameLearning((*rec)->learner(), *CleanReplay(**store, TestConfig()));
  LogRecord r;
  r.kind = RecordKind::kInterrupt;
  Status appended = (*store)->Append(r).get();
  EXPECT_EQ(appended.code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(appended.message(), HasSubstr("read-only"));
  EXPECT_TRUE((*rec)->Close().ok());
  rec->reset();
  store->reset();
  EXPECT_EQ(FileBytes(db()), before);
}

}  // namespace
}  // namespace aibo::storage
