#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include "storage/export.h"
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
using testing::SuccessfulEpisode;
using testing::TestConfig;
using testing::World;

// Collects acknowledgements from the writer thread.
struct Acks {
  std::mutex mu;
  std::vector<Status> statuses;
  AckCallback Callback() {
    return [this](const Status& s) {
      std::lock_guard<std::mutex> lk(mu);
      statuses.push_back(s);
    };
  }
  size_t failed() {
    std::lock_guard<std::mutex> lk(mu);
    size_t n = 0;
    for (const Status& s : statuses) n += !s.ok();
    return n;
  }
};

void Drive(Recorder* rec, World* world, int steps, const AckCallback& done = {}) {
  for (int i = 0; i < steps; ++i) {
    Status s = world->Step(rec, done);
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
}
// Drives `steps` steps of a World(seed) of its own, for a test that does not
// go on with that world.
void Drive(Recorder* rec, uint64_t seed, int steps) {
  World world(seed);
  Drive(rec, &world, steps);
}

class storage_StoreTest : public testing::TempDirTest {
 protected:
  std::unique_ptr<Store> Open(const learning::LearnerConfig& config = TestConfig()) {
    auto s = SqliteStore::Open(Path("aibo.db"), config, FastOptions());
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(*s) : nullptr;
  }
  // A store holding a few hundred steps, closed cleanly.
  void MakeStore(int steps = 400) {
    auto store = Open();
    auto rec = Recorder::Create(store.get(), {});
    ASSERT_TRUE(rec.ok());
    Drive(rec->get(), 5, steps);
    ASSERT_TRUE((*rec)->Close().ok());
  }
  // Opening aibo.db under `config` fails with `code` and a message that says
  // each of `says`, and leaves the file as it was.
  void ExpectOpenRefusedUntouched(StatusCode code, const std::vector<std::string>& says,
                                  const learning::LearnerConfig& config = TestConfig()) {
    const std::string before = FileBytes(Path("aibo.db"));
    auto store = SqliteStore::Open(Path("aibo.db"), config);
    ASSERT_FALSE(store.ok());
    EXPECT_EQ(store.status().code(), code);
    for (const std::string& s : says) EXPECT_THAT(store.status().message(), HasSubstr(s));
    EXPECT_EQ(FileBytes(Path("aibo.db")), before);
  }
};

TEST_F(storage_StoreTest, AcknowledgedRecordsReadBackInOrder) {
  auto store = Open();
  std::vector<std::future<Status>> acks;
  for (int i = 0; i < 600; ++i) {
    LogRecord r;
    r.kind = i % 2 ? RecordKind::kAct : RecordKind::kFrame;
    r.episode = 1 + i / 100;
    r.raw = {static_cast<double>(i % 2), 100.5 + i};
    r.probabilities = {0.25f, 0.75f};
    r.source = learning::ActionSource::kPerson;
    uint64_t seq = 0;
    acks.push_back(store->Append(r, &seq));
    EXPECT_EQ(seq, static_cast<uint64_t>(i + 1));
  }
  for (auto& a : acks) {
    Status s = a.get();
    EXPECT_TRUE(s.ok()) << s.ToString();
  }
  EXPECT_EQ(store->committed_seq(), 600u);
  std::vector<LogRecord> log = ReadAll(*store);
  ASSERT_EQ(log.size(), 600u);
  EXPECT_EQ(log[1].kind, RecordKind::kAct);
  EXPECT_EQ(log[2].raw, (std::vector<double>{0, 102.5}));
  EXPECT_EQ(log[3].probabilities, (std::vector<float>{0.25f, 0.75f}));
  EXPECT_EQ(log[3].source, learning::ActionSource::kPerson);
  auto episodes = store->Episodes();
  ASSERT_TRUE(episodes.ok());
  EXPECT_EQ(episodes->size(), 6u);
  EXPECT_FALSE(episodes->front().finished);
}

TEST_F(storage_StoreTest, TheWritersPageCacheStaysBoundedAsTheFileGrows) {
  const sqlite3_int64 before = sqlite3_memory_used();
  auto store = Open();
  ASSERT_NE(store, nullptr);
  // About 6 MB of records, three times SQLite's default cache (2000 KiB),
  // which would follow the file.
  std::vector<std::future<Status>> acks;
  for (int i = 0; i < 4000; ++i) {
    LogRecord r;
    r.kind = RecordKind::kFrame;
    r.episode = 1 + i / 100;
    r.raw.assign(200, 100.5 + i);
    uint64_t seq = 0;
    acks.push_back(store->Append(r, &seq));
  }
  for (auto& a : acks) ASSERT_TRUE(a.get().ok());
  const sqlite3_int64 grown = sqlite3_memory_used() - before;
  // The writer's 256 KiB and the connection's own structures.
  EXPECT_LT(grown, 1 << 20) << "SQLite holds " << grown << " bytes more";
}

TEST_F(storage_StoreTest, AConsistentReadSeesOneStateWhileTheWriterGoesOn) {
  auto store = Open();
  auto append = [&](uint64_t episode, int n) {
    for (int i = 0; i < n; ++i) {
      LogRecord r;
      r.kind = RecordKind::kFrame;
      r.episode = episode;
      r.raw = {0, 100.0 + i};
      ASSERT_TRUE(store->Append(r).get().ok());
    }
  };
  append(1, 50);
  Status s = store->ReadConsistent([&](const Store& view) -> Status {
    AIBO_ASSIGN_OR_RETURN(std::vector<EpisodeInfo> before, view.Episodes());
    EXPECT_EQ(before.size(), 1u);
    // The writer commits a new episode meanwhile: the view does not see it,
    // the store does.
    append(2, 30);
    AIBO_ASSIGN_OR_RETURN(uint64_t records, view.CountRecords(0));
    EXPECT_EQ(records, 50u);
    AIBO_ASSIGN_OR_RETURN(std::vector<EpisodeInfo> after, view.Episodes());
    EXPECT_EQ(after.size(), 1u);
    uint64_t read = 0;
    AIBO_RETURN_IF_ERROR(view.ReadLog(0, [&](const LogRecord&) {
      ++read;
      return Status::Ok();
    }));
    EXPECT_EQ(read, 50u);
    EXPECT_EQ(*store->CountRecords(0), 80u);
    // A view only reads.
    EXPECT_EQ(const_cast<Store&>(view).Flush().code(), StatusCode::kFailedPrecondition);
    return Status::Ok();
  });
  EXPECT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(store->Episodes()->size(), 2u);
}

TEST_F(storage_StoreTest, RecoveryFromSnapshotEqualsCleanReplayAndTheLiveLearner) {
  uint64_t live = 0;
  {
    auto store = Open();
    RecorderOptions ro;
    ro.writer.snapshot_every = 500;
    auto rec = Recorder::Create(store.get(), {}, ro);
    ASSERT_TRUE(rec.ok());
    Drive(rec->get(), 1, 2000);
    live = (*rec)->learner().Fingerprint();
    ASSERT_TRUE(store->Flush().ok());  // no Close: no snapshot at the end
  }
  auto store = Open();
  auto snapshots = store->ListSnapshots();
  ASSERT_TRUE(snapshots.ok());
  EXPECT_LE(snapshots->size(), 3u);  // pruned to keep_snapshots
  auto rec = Recorder::Create(store.get(), {});
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  EXPECT_TRUE((*rec)->recovery().used_snapshot);
  EXPECT_GT((*rec)->recovery().replayed, 0u);
  EXPECT_EQ((*rec)->recovery().replay.skipped, 0u)
      << (*rec)->recovery().replay.first_skip;
  EXPECT_EQ((*rec)->learner().Fingerprint(), live);
  ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, TestConfig()));
}

TEST_F(storage_StoreTest, RecoveryCreditsAPersonsDelayAtTheRecordedTimes) {
  learning::LearnerConfig delayed = TestConfig();
  delayed.feedback_delay = {200, 2000};
  learning::ManualClock clock(1'700'000'000'000'000);
  learning::Rng gaps(3);
  // Steps 50-800 ms apart, so feedback often judges a step before the last.
  auto drive = [&](Recorder* rec, int steps) {
    World world(1);
    for (int i = 0; i < steps; ++i) {
      clock.Advance(static_cast<int64_t>(50'000 + gaps.Next() % 750'000));
      ASSERT_TRUE(world.Step(rec, {}).ok());
    }
  };
  uint64_t live = 0;
  {
    auto store = SqliteStore::Open(Path("delayed.db"), delayed, FastOptions());
    ASSERT_TRUE(store.ok());
    RecorderOptions ro;
    ro.writer.snapshot_every = 700;
    auto rec = Recorder::Create(store->get(), {.clock = &clock}, ro);
    ASSERT_TRUE(rec.ok());
    drive(rec->get(), 2000);
    live = (*rec)->learner().Fingerprint();
    ASSERT_TRUE((*store)->Flush().ok());
  }
  // The same person without the delay credited learns something else.
  {
    auto store = SqliteStore::Open(Path("prompt.db"), TestConfig(), FastOptions());
    ASSERT_TRUE(store.ok());
    auto rec = Recorder::Create(store->get(), {.clock = &clock});
    ASSERT_TRUE(rec.ok());
    gaps = learning::Rng(3);
    drive(rec->get(), 2000);
    EXPECT_NE((*rec)->learner().Fingerprint(), live);
  }
  auto store = SqliteStore::Open(Path("delayed.db"), delayed, FastOptions());
  ASSERT_TRUE(store.ok());
  clock.Advance(3'600'000'000);  // recovered an hour later
  auto rec = Recorder::Create(store->get(), {.clock = &clock});
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  EXPECT_TRUE((*rec)->recovery().used_snapshot);
  EXPECT_EQ((*rec)->learner().Fingerprint(), live);
  learning::ReplayClock replay_clock;
  ExpectSameLearning((*rec)->learner(),
                     *CleanReplay(**store, delayed, true, &replay_clock));
  // After the replay the learner reads the live clock again.
  ASSERT_TRUE((*rec)->Observe(std::vector<double>{1, 400}, {}).ok());
  auto f = (*rec)->Praise({});
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->time_micros, clock.NowMicros());
}

TEST_F(storage_StoreTest, RecoveryKeepsTheEpisodePathOfSkippedRevisitedFinals) {
  // A snapshot taken mid-episode must carry the episode's path: scolding after
  // recovery, at a state passed before the snapshot, is no final state.
  learning::LearnerConfig c = TestConfig(0);
  c.reward.skip_revisited_finals = true;
  const std::vector<double> a = {0, 150}, b = {1, 850};
  {
    auto store = Open(c);
    auto rec = Recorder::Create(store.get(), {});
    ASSERT_TRUE(rec.ok());
    ASSERT_TRUE((*rec)->Observe(a).ok());
    ASSERT_TRUE(
        (*rec)->Act(learning::ActionId::kSitDown, learning::ActionSource::kPolicy).ok());
    ASSERT_TRUE((*rec)->Observe(b).ok());
    (*rec)->Snapshot();
    ASSERT_TRUE(store->Flush().ok());
  }
  auto store = Open(c);
  auto rec = Recorder::Create(store.get(), {});
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  EXPECT_TRUE((*rec)->recovery().used_snapshot);
  EXPECT_EQ((*rec)->recovery().replayed, 0u);
  const size_t negatives = (*rec)->learner().reward_model().num_negative();
  Status act = (*rec)->Act(learning::ActionId::kStandUp, learning::ActionSource::kPolicy);
  ASSERT_TRUE(act.ok()) << act.ToString();
  ASSERT_TRUE((*rec)->Observe(a).ok());
  auto fb = (*rec)->Scold();
  ASSERT_TRUE(fb.ok());
  EXPECT_TRUE(fb->revisited);
  EXPECT_EQ((*rec)->learner().reward_model().num_negative(), negatives);
  ASSERT_TRUE((*rec)->Close().ok());
  ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, c));
}

TEST_F(storage_StoreTest, RecoveryContinuesTheOpenEpisode) {
  uint64_t episode = 0;
  {
    auto store = Open();
    auto rec = Recorder::Create(store.get(), {});
    World world(2);
    Drive(rec->get(), &world, 300);
    ASSERT_TRUE((*rec)->Observe(world.Frame()).ok());
    episode = (*rec)->episode();
    ASSERT_TRUE(store->Flush().ok());
  }
  auto store = Open();
  auto rec = Recorder::Create(store.get(), {});
  ASSERT_TRUE(rec.ok());
  EXPECT_EQ((*rec)->episode(), episode);
  EXPECT_TRUE((*rec)->learner().has_state());
  Drive(rec->get(), 3, 300);
  ASSERT_TRUE((*rec)->Close().ok());
  ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, TestConfig()));
}

TEST_F(storage_StoreTest, ChangedDiscretizationAndMemoryRederiveFromTheWholeLog) {
  MakeStore(1500);
  learning::LearnerConfig changed = TestConfig(2);
  changed.sensors[1].discretizer = *learning::Discretizer::EqualWidth(100, 900, 8);
  auto store = Open(changed);
  ASSERT_NE(store, nullptr);
  EXPECT_TRUE(store->config_changed());
  RecorderOptions ro;
  std::vector<uint64_t> progress;
  ro.recover.progress_every = 100;
  ro.recover.progress = [&](uint64_t done, uint64_t total) {
    progress.push_back(done);
    EXPECT_LE(done, total);
  };
  auto rec = Recorder::Create(store.get(), {}, ro);
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  EXPECT_TRUE((*rec)->recovery().rederived);
  EXPECT_FALSE((*rec)->recovery().used_snapshot);
  EXPECT_GT(progress.size(), 5u);
  auto reference = CleanReplay(*store, changed, /*strict=*/false);
  ExpectSameLearning((*rec)->learner(), *reference);
  EXPECT_EQ((*rec)->learner().state_space().memory_length(), 2);
  auto configs = store->Configs();
  ASSERT_TRUE(configs.ok());
  EXPECT_EQ(configs->size(), 2u);
  ASSERT_TRUE((*rec)->Close().ok());
  rec->reset();
  store.reset();

  // Reopening under the new config uses the snapshot taken under it.
  store = Open(changed);
  EXPECT_FALSE(store->config_changed());
  auto again = Recorder::Create(store.get(), {});
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE((*again)->recovery().used_snapshot);
  EXPECT_EQ((*again)->learner().Fingerprint(), reference->Fingerprint());
}

TEST_F(storage_StoreTest, DifferentActionSetIsRefusedNamingTheField) {
  MakeStore();
  learning::LearnerConfig fewer = TestConfig();
  std::vector<learning::ActionId> some(fewer.actions.actions().begin(),
                                       fewer.actions.actions().begin() + 13);
  fewer.actions = *learning::ActionSet::Create(some);
  ExpectOpenRefusedUntouched(
      StatusCode::kFailedPrecondition,
      {"actions differ: stored config enables 24 actions", "new config 13"}, fewer);
}

TEST_F(storage_StoreTest, FileThatIsNotADatabaseIsRefusedUntouched) {
  {
    std::ofstream out(Path("aibo.db"), std::ios::binary);
    for (int i = 0; i < 500; ++i) out << "not a database, just words. ";
  }
  ExpectOpenRefusedUntouched(StatusCode::kDataLoss,
                             {Path("aibo.db"), "file is not a database"});
}

TEST_F(storage_StoreTest, TruncatedDatabaseIsRefusedUntouched) {
  MakeStore(2000);
  const auto size = std::filesystem::file_size(Path("aibo.db"));
  std::filesystem::resize_file(Path("aibo.db"), size / 2 + 100);
  ExpectOpenRefusedUntouched(StatusCode::kDataLoss, {Path("aibo.db"), "truncated"});
}

TEST_F(storage_StoreTest, CorruptPagesFailTheIntegrityCheckUntouched) {
  MakeStore(2000);
  {
    std::fstream f(Path("aibo.db"), std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(4096 * 3 + 8);
    for (int i = 0; i < 3000; ++i) f.put(static_cast<char>(0xA5));
  }
  ExpectOpenRefusedUntouched(StatusCode::kDataLoss, {Path("aibo.db")});
}

TEST_F(storage_StoreTest, NewerSchemaIsRefusedUntouched) {
  MakeStore();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(Path("aibo.db").c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "PRAGMA user_version=7", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  ExpectOpenRefusedUntouched(StatusCode::kFailedPrecondition,
                             {"schema version 7", Path("aibo.db")});
}

TEST_F(storage_StoreTest, SecondOpenIsRefusedNamingTheHoldersPid) {
  auto first = Open();
  ASSERT_NE(first, nullptr);
  auto second = SqliteStore::Open(Path("aibo.db"), TestConfig());
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(second.status().message(),
              HasSubstr("process " + std::to_string(getpid())));
  first.reset();
  EXPECT_TRUE(SqliteStore::Open(Path("aibo.db"), TestConfig()).ok());
}

TEST_F(storage_StoreTest, StaleLockFileDoesNotBlock) {
  std::ofstream(Path("aibo.db.lock")) << "999999\n";
  EXPECT_TRUE(SqliteStore::Open(Path("aibo.db"), TestConfig()).ok());
}

TEST_F(storage_StoreTest, DiskFullFailsAppendsCleanlyAndRecoversWhenSpaceReturns) {
  MakeStore(200);
  auto store = Open();
  auto rec = Recorder::Create(store.get(), {});
  ASSERT_TRUE(rec.ok());
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(Path("aibo.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr),
            SQLITE_OK);
  sqlite3_stmt* q = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA page_count", -1, &q, nullptr);
  ASSERT_EQ(sqlite3_step(q), SQLITE_ROW);
  const int64_t pages = sqlite3_column_int64(q, 0);
  sqlite3_finalize(q);
  sqlite3_close(db);
  ASSERT_TRUE(store->SetPageLimit(static_cast<uint64_t>(pages) + 3).ok());

  Acks acks;
  World world(11);
  Status first_error;
  for (int i = 0; i < 20000 && first_error.ok(); ++i) {
    ASSERT_TRUE(world.Step(rec->get(), acks.Callback()).ok());
    if (i % 50 == 0) first_error = store->Flush();
  }
  ASSERT_FALSE(first_error.ok()) << "the page limit was never reached";
  EXPECT_EQ(first_error.code(), StatusCode::kResourceExhausted);
  EXPECT_THAT(first_error.message(), HasSubstr("full"));
  EXPECT_THAT(first_error.message(), HasSubstr(Path("aibo.db")));
  EXPECT_GT(acks.failed(), 0u);
  // Still refusing, with the same error, until the learner is rebuilt.
  auto refused = store->Append(LogRecord{});
  EXPECT_EQ(refused.get().code(), StatusCode::kResourceExhausted);

  // What was acknowledged is consistent: a clean replay of it works.
  const uint64_t committed = store->committed_seq();
  EXPECT_EQ(ReadAll(*store).size(), committed);
  auto clean = CleanReplay(*store, TestConfig());

  ASSERT_TRUE(store->SetPageLimit(0).ok());
  ASSERT_TRUE((*rec)->Resync().ok());
  ExpectSameLearning((*rec)->learner(), *clean);
  Acks after;
  Drive(rec->get(), &world, 300, after.Callback());
  ASSERT_TRUE(store->Flush().ok());
  EXPECT_EQ(after.failed(), 0u);
  EXPECT_GT(store->committed_seq(), committed);
  ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, TestConfig()));
}

TEST_F(storage_StoreTest, DeletedEpisodeIsReDerivedAwayAndRecoveryReproducesIt) {
  uint64_t fingerprint = 0;
  uint64_t victim = 0;
  {
    auto store = Open();
    auto rec = Recorder::Create(store.get(), {});
    World world(21);
    Drive(rec->get(), &world, 1500);
    ASSERT_TRUE(store->Flush().ok());
    victim = SuccessfulEpisode(*store, 3);
    ASSERT_NE(victim, 0u);
    const uint64_t before = (*rec)->learner().Fingerprint();
    EXPECT_EQ((*rec)->DeleteEpisode(victim).code(), StatusCode::kOk);
    EXPECT_NE((*rec)->learner().Fingerprint(), before);
    ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, TestConfig()));
    EXPECT_EQ((*rec)->DeleteEpisode(victim).code(), StatusCode::kNotFound);
    ASSERT_TRUE((*rec)->Observe(world.Frame()).ok());
    EXPECT_EQ((*rec)->DeleteEpisode((*rec)->episode()).code(),
              StatusCode::kFailedPrecondition);
    Drive(rec->get(), &world, 200);
    fingerprint = (*rec)->learner().Fingerprint();
    ASSERT_TRUE(store->Flush().ok());
    ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, TestConfig()));
  }
  auto store = Open();
  auto rec = Recorder::Create(store.get(), {});
  ASSERT_TRUE(rec.ok());
  EXPECT_EQ((*rec)->learner().Fingerprint(), fingerprint);
  auto episodes = store->Episodes();
  bool marked = false;
  for (const EpisodeInfo& e : *episodes) marked |= e.id == victim && e.deleted;
  EXPECT_TRUE(marked);
}

// Drives until the robot ends an episode itself; returns that log episode.
uint64_t DriveToASelfEnding(Recorder* rec, World* world) {
  for (int i = 0; i < 5000; ++i) {
    const uint64_t episode = rec->episode();
    auto s = rec->Observe(world->Frame());
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    if (!s.ok()) return 0;
    if (s->episode_ended) return episode;
    EXPECT_TRUE(rec->Choose().ok());
  }
  ADD_FAILURE() << "the robot never ended an episode itself";
  return 0;
}

TEST_F(storage_StoreTest, AJudgedEndingIsReplayedAndStruckWithItsEpisode) {
  uint64_t judged = 0;
  uint64_t fingerprint = 0;
  {
    auto store = Open();
    auto rec = Recorder::Create(store.get(), {});
    ASSERT_TRUE(rec.ok());
    World world(41);
    Drive(rec->get(), &world, 600);
    judged = DriveToASelfEnding(rec->get(), &world);
    ASSERT_NE(judged, 0u);
    // The next episode begins and moves on; a snapshot falls in between.
    ASSERT_TRUE((*rec)->Observe(world.Frame()).ok());
    ASSERT_TRUE((*rec)->Choose().ok());
    (*rec)->Snapshot();
    ASSERT_TRUE((*rec)->Observe(world.Frame()).ok());
    const uint64_t before = (*rec)->learner().Fingerprint();
    auto j = (*rec)->JudgeEnding(false);
    ASSERT_TRUE(j.ok()) << j.status().ToString();
    EXPECT_NE((*rec)->learner().Fingerprint(), before);
    EXPECT_EQ((*rec)->JudgeEnding(true).status().code(), StatusCode::kFailedPrecondition);
    Drive(rec->get(), &world, 50);
    ASSERT_TRUE(store->Flush().ok());
    ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, TestConfig()));
    bool found = false;
    for (const LogRecord& r : ReadAll(*store)) {
      if (r.kind != RecordKind::kJudgeEnding || r.target != judged) continue;
      found = true;
      EXPECT_EQ(r.outcome, learning::Outcome::kFailure);
    }
    EXPECT_TRUE(found);
    std::ostringstream jsonl;
    ASSERT_TRUE(ExportJsonl(*store, &jsonl).ok());
    EXPECT_THAT(jsonl.str(), HasSubstr("\"judged_episode\":" + std::to_string(judged)));
    // The judged episode is still listed as it ended, and the next one is open.
    auto episodes = store->Episodes();
    ASSERT_TRUE(episodes.ok());
    for (const EpisodeInfo& e : *episodes) {
      if (e.id == judged) {
        EXPECT_TRUE(e.finished);
      }
    }
    fingerprint = (*rec)->learner().Fingerprint();
    ASSERT_TRUE((*rec)->Close().ok());
  }
  {
    // Recovery (snapshot plus the log after it) reproduces the judgement.
    auto store = Open();
    auto rec = Recorder::Create(store.get(), {});
    ASSERT_TRUE(rec.ok());
    EXPECT_EQ((*rec)->learner().Fingerprint(), fingerprint);
    // Deleting the judged episode strikes its judgement too: a strict replay
    // of what is left has nothing to refuse.
    ASSERT_TRUE((*rec)->DeleteEpisode(judged).ok());
    ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, TestConfig()));
    EXPECT_NE((*rec)->learner().Fingerprint(), fingerprint);
  }
}

TEST_F(storage_StoreTest, RemovedRewardEntryStaysRemovedAfterRecovery) {
  uint64_t removed = 0;
  {
    auto store = Open();
    auto rec = Recorder::Create(store.get(), {});
    Drive(rec->get(), 31, 500);
    auto entries = (*rec)->learner().reward_model().List();
    ASSERT_FALSE(entries.empty());
    removed = entries.front().id;
    ASSERT_TRUE((*rec)->RemoveRewardEntry(removed).ok());
    ASSERT_TRUE((*rec)->Close().ok());
    auto stored = store->RewardEntries();
    ASSERT_TRUE(stored.ok());
    EXPECT_EQ(stored->size(), (*rec)->learner().reward_model().size());
  }
  auto store = Open();
  auto rec = Recorder::Create(store.get(), {});
  for (const auto& e : (*rec)->learner().reward_model().List()) EXPECT_NE(e.id, removed);
  ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, TestConfig()));
}

TEST_F(storage_StoreTest, ExportedJsonLinesImportIntoAFreshStoreThatLearnsTheSame) {
  std::stringstream jsonl, csv, episodes_csv;
  uint64_t fingerprint = 0;
  size_t frames = 0;
  {
    auto store = Open();
    auto rec = Recorder::Create(store.get(), {});
    Drive(rec->get(), 41, 800);
    ASSERT_TRUE((*rec)->Close().ok());
    fingerprint = (*rec)->learner().Fingerprint();
    for (const LogRecord& r : ReadAll(*store)) frames += r.kind == RecordKind::kFrame;
    ASSERT_TRUE(ExportJsonl(*store, &jsonl).ok());
    ASSERT_TRUE(ExportTransitionsCsv(*store, &csv).ok());
    ASSERT_TRUE(ExportEpisodesCsv(*store, &episodes_csv).ok());
  }
  std::string header;
  std::getline(csv, header);
  EXPECT_THAT(header, HasSubstr("Pink_Ball,Distance"));
  size_t rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, frames);
  EXPECT_THAT(jsonl.str(), HasSubstr("\"kind\":\"frame\""));
  EXPECT_THAT(episodes_csv.str(), HasSubstr("episode,start_us,end_us,outcome"));

  auto fresh = SqliteStore::Open(Path("imported.db"), TestConfig(), FastOptions());
  ASSERT_TRUE(fresh.ok());
  Status s = ImportJsonl(&jsonl, fresh->get());
  ASSERT_TRUE(s.ok()) << s.ToString();
  auto rec = Recorder::Create(fresh->get(), {});
  ASSERT_TRUE(rec.ok());
  EXPECT_EQ((*rec)->learner().Fingerprint(), fingerprint);

  std::stringstream again(jsonl.str());
  EXPECT_EQ(ImportJsonl(&again, fresh->get()).code(), StatusCode::kFailedPrecondition);
}

// The daemon's way: it owns the learner and reports each call to a LogWriter.
TEST_F(storage_StoreTest, LogWriterBesideADaemonOwnedLearnerRecoversTheSameLearner) {
  uint64_t live = 0;
  {
    auto store = Open();
    auto learner = learning::MakeLearner(TestConfig(), {});
    ASSERT_TRUE(learner.ok());
    auto recovered = Recover(store.get(), learner->get());
    ASSERT_TRUE(recovered.ok());
    auto writer = LogWriter::Create(store.get(), learner->get(), recovered->anchors);
    ASSERT_TRUE(writer.ok());
    learning::Learner* l = learner->get();
    World world(51);
    learning::Choice choice;
    for (int i = 0; i < 600; ++i) {
      std::vector<double> raw = world.Frame();
      auto s = l->Observe(raw);
      ASSERT_TRUE(s.ok());
      (*writer)->Frame(raw, *s);
      if (s->episode_ended) continue;
      if (i % 37 == 0) {
        auto f = l->Praise();
        ASSERT_TRUE(f.ok());
        (*writer)->Feedback(true, *f);
      } else if (i % 5 == 0) {
        ASSERT_TRUE(
            l->Act(learning::ActionId::kSitDown, learning::ActionSource::kPerson).ok());
        (*writer)->Action(learning::ActionId::kSitDown, learning::ActionSource::kPerson,
                          {});
      } else {
        ASSERT_TRUE(l->ChooseInto(&choice).ok());
        (*writer)->Action(choice.action, learning::ActionSource::kPolicy,
                          choice.probabilities);
      }
    }
    live = l->Fingerprint();
    ASSERT_TRUE(store->Flush().ok());
  }
  auto store = Open();
  auto rec = Recorder::Create(store.get(), {});
  ASSERT_TRUE(rec.ok());
  EXPECT_EQ((*rec)->learner().Fingerprint(), live);
  auto episodes = store->Episodes();
  ASSERT_TRUE(episodes.ok());
  EXPECT_GT(episodes->size(), 10u);
}

TEST_F(storage_StoreTest, MigratesAnOldDatabaseForward) {
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(Path("aibo.db").c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE unrelated(x)", nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  auto store = Open();
  ASSERT_NE(store, nullptr);
  EXPECT_TRUE(store->Append(LogRecord{}).get().ok());
}

}  // namespace
}  // namespace aibo::storage
