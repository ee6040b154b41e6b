// Parameter changes and dreams as log records: a replay of the log alone (no
// snapshot) repeats them and ends bit for bit where the live learner is.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sstream>

#include "learning/dreamer.h"
#include "storage/dream_episodes.h"
#include "storage/export.h"
#include "storage/record_payload.h"
#include "storage/recorder.h"
#include "storage/sqlite_store.h"
#include "tests/storage/test_util.h"
#include "tests/storage/world.h"

namespace aibo::storage {
namespace {

using testing::CleanReplay;
using testing::ExpectSameLearning;
using ::testing::HasSubstr;
using testing::ReadAll;
using testing::SuccessfulEpisode;
using testing::TestConfig;
using testing::World;

class storage_DreamRecordTest : public testing::TempDirTest {
 protected:
  std::unique_ptr<Store> Open() {
    StoreOptions o;
    o.max_batch_delay = std::chrono::milliseconds(1);
    auto s = SqliteStore::Open(Path("aibo.db"), TestConfig(), o);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(*s) : nullptr;
  }
  static void Drive(Recorder* rec, World* world, int steps) {
    for (int i = 0; i < steps; ++i) ASSERT_TRUE(world->Step(rec, {}).ok());
  }
  // Dreams over everything stored so far and installs the result, as aibod does.
  static void DreamAndInstall(Store* store, Recorder* rec,
                              const learning::DreamOptions& options) {
    ASSERT_TRUE(store->Flush().ok());
    const uint64_t upto = store->committed_seq();
    auto episodes = CollectDreamEpisodes(*store, upto);
    ASSERT_TRUE(episodes.ok()) << episodes.status().ToString();
    ASSERT_FALSE(episodes->empty());
    std::unique_ptr<learning::DreamInputs> inputs;
    ASSERT_TRUE(rec->learner().CopyDreamInputs(&inputs).ok());
    auto result = learning::Dream(*inputs, *episodes, options);
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    ASSERT_GT(result->updates, 0u);
    ASSERT_TRUE(rec->InstallDream(std::move(result->table), options, upto).ok());
  }
};

learning::DreamOptions SomeDream() {
  learning::DreamOptions o;
  o.max_passes = 8;
  o.rbf = true;
  o.model_replay = true;
  o.planning_updates = 500;
  o.filter.outcomes = {learning::Outcome::kSuccess, learning::Outcome::kFailure};
  return o;
}

TEST_F(storage_DreamRecordTest, ParamChangesAndDreamsReplayFromTheLogAlone) {
  uint64_t live = 0;
  {
    auto store = Open();
    RecorderOptions ro;
    ro.writer.snapshot_every = 0;  // the log alone
    auto rec = Recorder::Create(store.get(), {}, ro);
    ASSERT_TRUE(rec.ok());
    World world(3);
    Drive(rec->get(), &world, 600);
    learning::LiveParams p = *(*rec)->learner().live_params();
    p.alpha = 0.5;
    p.remote_control_reward = 0.25;
    ASSERT_TRUE((*rec)->SetLiveParams(p).ok());
    // A refused change records nothing and changes nothing.
    learning::LiveParams bad = p;
    bad.gamma = 7;
    Status refused = (*rec)->SetLiveParams(bad);
    EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(refused.message(), HasSubstr("gamma"));
    EXPECT_EQ((*rec)->learner().live_params()->gamma, p.gamma);
    Drive(rec->get(), &world, 300);
    const uint64_t before = (*rec)->learner().Fingerprint();
    DreamAndInstall(store.get(), rec->get(), SomeDream());
    EXPECT_NE((*rec)->learner().Fingerprint(), before);
    Drive(rec->get(), &world, 200);
    live = (*rec)->learner().Fingerprint();
    ASSERT_TRUE(store->Flush().ok());
    ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, TestConfig()));
    std::vector<uint64_t> outside;
    for (const LogRecord& r : ReadAll(*store)) {
      if (r.kind == RecordKind::kSetParams || r.kind == RecordKind::kDream)
        outside.push_back(r.seq);
    }
    EXPECT_EQ(outside.size(), 2u);
    // Neither opens or extends an episode.
    auto episodes = store->Episodes();
    ASSERT_TRUE(episodes.ok());
    for (const EpisodeInfo& e : *episodes) {
      for (uint64_t seq : outside) {
        EXPECT_NE(e.first_seq, seq);
        EXPECT_NE(e.last_seq, seq);
      }
    }
  }
  auto store = Open();
  RecorderOptions ro;
  ro.recover.ignore_snapshots = true;
  auto rec = Recorder::Create(store.get(), {}, ro);
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  EXPECT_FALSE((*rec)->recovery().used_snapshot);
  EXPECT_EQ((*rec)->recovery().replay.skipped, 0u)
      << (*rec)->recovery().replay.first_skip;
  EXPECT_EQ((*rec)->learner().Fingerprint(), live);
  EXPECT_DOUBLE_EQ((*rec)->learner().live_params()->alpha, 0.5);
  EXPECT_DOUBLE_EQ((*rec)->learner().live_params()->remote_control_reward, 0.25);

  // And through a snapshot: it carries the parameters.
  ASSERT_TRUE((*rec)->Close().ok());
  rec->reset();
  auto again = Recorder::Create(store.get(), {});
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE((*again)->recovery().used_snapshot);
  EXPECT_EQ((*again)->learner().Fingerprint(), live);
  EXPECT_DOUBLE_EQ((*again)->learner().live_params()->alpha, 0.5);

  // The export names both records.
  std::ostringstream out;
  ASSERT_TRUE(ExportJsonl(*store, &out).ok());
  EXPECT_THAT(out.str(), HasSubstr("\"kind\":\"set_params\""));
  EXPECT_THAT(out.str(), HasSubstr("\"kind\":\"dream\""));
  EXPECT_THAT(out.str(), HasSubstr("alpha=0.5"));
}

TEST_F(storage_DreamRecordTest, DeletingAnEpisodeDreamsAgainWithoutIt) {
  auto store = Open();
  auto rec = Recorder::Create(store.get(), {});
  ASSERT_TRUE(rec.ok());
  World world(8);
  Drive(rec->get(), &world, 800);
  DreamAndInstall(store.get(), rec->get(), SomeDream());
  Drive(rec->get(), &world, 50);
  ASSERT_TRUE(store->Flush().ok());
  const uint64_t victim = SuccessfulEpisode(*store, 2);
  ASSERT_NE(victim, 0u);
  const uint64_t before = (*rec)->learner().Fingerprint();
  ASSERT_TRUE((*rec)->DeleteEpisode(victim).ok());
  EXPECT_NE((*rec)->learner().Fingerprint(), before);
  EXPECT_EQ((*rec)->recovery().replay.skipped, 0u)
      << (*rec)->recovery().replay.first_skip;
  ExpectSameLearning((*rec)->learner(), *CleanReplay(*store, TestConfig()));
}

TEST_F(storage_DreamRecordTest, ADamagedDreamRecordIsReportedNotHalfApplied) {
  auto store = Open();
  LogRecord r;
  r.kind = RecordKind::kDream;
  r.payload = "max_passes=lots";
  r.target = 0;
  ASSERT_TRUE(store->Append(r).get().ok());
  auto learner = learning::MakeLearner(TestConfig(), {});
  ASSERT_TRUE(learner.ok());
  const uint64_t before = (*learner)->Fingerprint();
  Status s = ReplayInto(learner->get(), ReadAll(*store));
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_THAT(s.message(), HasSubstr("log record 1 (dream)"));
  EXPECT_THAT(s.message(), HasSubstr("max_passes"));
  EXPECT_EQ((*learner)->Fingerprint(), before);
}

TEST(storage_RecordPayloadTest, RoundTripsAndNamesWhatIsWrong) {
  learning::LiveParams p{0.1, 0.2, 0.3, 9, 0.05, 1.0 / 3};
  auto back = DecodeLiveParams(EncodeLiveParams(p));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(*back, p);  // bit for bit
  learning::DreamOptions o = SomeDream();
  o.rbf_width = {0.5, 2};
  o.filter.modes = {"teach", "online"};
  o.filter.since_micros = 12345;
  auto d = DecodeDreamOptions(EncodeDreamOptions(o));
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(EncodeDreamOptions(*d), EncodeDreamOptions(o));
  EXPECT_EQ(d->rbf_width, o.rbf_width);
  EXPECT_EQ(d->filter.outcomes, o.filter.outcomes);

  struct Case {
    std::string text, names;
  };
  for (const Case& c : std::vector<Case>{
           {"alpha=0.1 gamma=0.2 lambda=0.3 beta=9 epsilon=0.1", "r_rc is missing"},
           {"alpha=x gamma=0.2 lambda=0.3 beta=9 epsilon=0.1 r_rc=1",
            "alpha is not a number"},
           {"alpha=0.1 gamma=0.2 lambda=0.3 beta=9 epsilon=0.1 r_rc=1 colour=red",
            "unknown key 'colour'"},
           {"alpha=0.1 alpha=0.2", "alpha given twice"},
           {"alpha", "'alpha' is not key=value"},
       }) {
    auto r = DecodeLiveParams(c.text);
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << c.text;
    EXPECT_THAT(r.status().message(), HasSubstr(c.names)) << c.text;
  }
  // Counts past an int are refused, not converted (undefined behaviour,
  // found by fuzz/record_payload_fuzzer.cc; UBSan builds catch a regression).
  for (const char* count : {"4.6e89", "2147483648", "-2147483649", "nan", "1.5"}) {
    std::string big = EncodeDreamOptions(o);
    const size_t at = big.find("planning_updates=") + 17;
    big.replace(at, big.find(' ', at) - at, count);
    auto b = DecodeDreamOptions(big);
    EXPECT_EQ(b.status().code(), StatusCode::kInvalidArgument) << count;
    EXPECT_THAT(
        b.status().message(),
        HasSubstr("planning_updates is not an integer in -2147483648..2147483647"))
        << count;
  }
  // A list with an empty item is refused: it would not read back as written
  // (found by fuzz/record_payload_fuzzer.cc: "modes=teach,," read as
  // [teach, ""], which is written "teach," and read back as [teach]).
  for (const char* modes : {"teach,,", "teach,", ",teach", "teach,,online"}) {
    std::string text = EncodeDreamOptions(o);
    text.replace(text.find("modes="), std::string::npos, std::string("modes=") + modes);
    auto m = DecodeDreamOptions(text);
    EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument) << modes;
    EXPECT_THAT(m.status().message(),
                HasSubstr("modes is not a comma-separated list without empty items"))
        << modes;
  }
  std::string bad = EncodeDreamOptions(o);
  bad.replace(bad.find("outcomes=success"), 16, "outcomes=maybe");
  auto r = DecodeDreamOptions(bad);
  EXPECT_THAT(r.status().message(), HasSubstr("unknown outcome 'maybe'"));
}

// Records -> dream episodes: runs split at interruptions (nothing learnt across
// the gap), outcomes from the feedback, deleted episodes and runs without a
// transition left out.
TEST(storage_DreamEpisodesTest, SplitsAtInterruptionsAndSkipsDeletedEpisodes) {
  std::vector<LogRecord> records;
  uint64_t seq = 0;
  auto add = [&](uint64_t episode, RecordKind kind, double value = 0,
                 bool transition = false) {
    LogRecord r;
    r.seq = ++seq;
    r.kind = kind;
    r.episode = episode;
    r.time_micros = static_cast<int64_t>(seq);
    r.raw = {value};
    r.transition = transition;
    r.action = learning::ActionId::kSitDown;
    if (seq == 1) r.mode = "teach";
    records.push_back(r);
  };
  add(1, RecordKind::kFrame, 0);
  add(1, RecordKind::kAct);
  add(1, RecordKind::kFrame, 1, true);
  add(1, RecordKind::kInterrupt);
  add(1, RecordKind::kFrame, 5);  // a new run after the gap
  add(1, RecordKind::kAct);
  add(1, RecordKind::kFrame, 6, true);
  add(1, RecordKind::kAct);
  add(1, RecordKind::kFrame, 7, true);
  add(1, RecordKind::kPraise);
  add(2, RecordKind::kFrame, 0);  // deleted below
  add(2, RecordKind::kAct);
  add(2, RecordKind::kFrame, 1, true);
  add(2, RecordKind::kScold);
  add(3, RecordKind::kFrame, 0);  // no transition: nothing to replay
  add(3, RecordKind::kEndEpisode);

  DreamEpisodeBuilder builder({2});
  for (const LogRecord& r : records) builder.Add(r);
  std::vector<learning::DreamEpisode> out = builder.Finish();
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].start_raw, std::vector<double>{0});
  ASSERT_EQ(out[0].steps.size(), 1u);
  EXPECT_EQ(out[1].start_raw, std::vector<double>{5});
  ASSERT_EQ(out[1].steps.size(), 2u);
  EXPECT_EQ(out[1].steps[1].raw, std::vector<double>{7});
  for (const auto& e : out) {
    EXPECT_EQ(e.outcome, learning::Outcome::kSuccess);
    EXPECT_EQ(e.mode, "teach");
    EXPECT_EQ(e.end_time_micros, 10);
  }
}

}  // namespace
}  // namespace aibo::storage
