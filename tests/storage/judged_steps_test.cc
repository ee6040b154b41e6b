// The log's judged steps, as a Recorder writes them and the ambiguity finder
// reads them: the keys are the ones the learner recorded its entries under,
// judgements of endings count, deleted episodes and removed entries do not.
#include "storage/judged_steps.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "storage/recorder.h"
#include "storage/sqlite_store.h"
#include "tests/storage/test_util.h"
#include "tests/storage/world.h"

namespace aibo::storage {
namespace {

using learning::ActionId;
using testing::TestConfig;

class storage_JudgedStepsTest : public testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    auto s = SqliteStore::Open(Path("aibo.db"), TestConfig(1));
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    store_ = std::move(*s);
    auto rec = Recorder::Create(store_.get(), {});
    ASSERT_TRUE(rec.ok()) << rec.status().ToString();
    rec_ = std::move(*rec);
  }

  // From (no ball, 800 mm): `first`, then sit_down to (ball, distance); then
  // praise or scolding (a judgement of the ending when the robot ended it).
  void Episode(ActionId first, double distance, bool praise) {
    ASSERT_TRUE(rec_->Observe(std::vector<double>{0, 800}).ok());
    ASSERT_TRUE(rec_->Act(first, learning::ActionSource::kPerson).ok());
    ASSERT_TRUE(rec_->Observe(std::vector<double>{1, 600}).ok());
    ASSERT_TRUE(rec_->Act(ActionId::kSitDown, learning::ActionSource::kPerson).ok());
    auto step = rec_->Observe(std::vector<double>{1, distance});
    ASSERT_TRUE(step.ok());
    auto fb = step->episode_ended ? rec_->JudgeEnding(praise)
                                  : (praise ? rec_->Praise() : rec_->Scold());
    ASSERT_TRUE(fb.ok()) << fb.status().ToString();
  }

  std::vector<learning::AmbiguityReport> Reports(JudgedStepStats* stats = nullptr) {
    EXPECT_TRUE(store_->Flush().ok());
    const learning::Learner& l = rec_->learner();
    learning::AmbiguityFinder finder(l.reward_model().options(),
                                     l.state_space().num_sensors());
    StatusOr<JudgedStepStats> s = CollectJudgedSteps(*store_, &finder);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    if (stats != nullptr && s.ok()) *stats = *s;
    return finder.Reports(l.state_space(), l.reward_model());
  }

  std::unique_ptr<Store> store_;
  std::unique_ptr<Recorder> rec_;
};

TEST_F(storage_JudgedStepsTest, PraiseAndAJudgedEndingInOneBinAreOneAmbiguity) {
  Episode(ActionId::kWalkForward, 350, true);
  Episode(ActionId::kTurnLeft, 450, false);  // ends itself there: a judged ending
  JudgedStepStats stats;
  std::vector<learning::AmbiguityReport> reports = Reports(&stats);
  EXPECT_EQ(stats.judgements, 2u);
  ASSERT_EQ(reports.size(), 1u);
  const learning::AmbiguityReport& r = reports[0];
  EXPECT_EQ(r.praised_history.actions,
            (std::vector<ActionId>{ActionId::kWalkForward, ActionId::kSitDown}));
  EXPECT_EQ(r.scolded_history.actions,
            (std::vector<ActionId>{ActionId::kTurnLeft, ActionId::kSitDown}));
  ASSERT_GE(r.best, 0);
  EXPECT_EQ(r.sensors[r.best].name, "Distance");
  EXPECT_FALSE(r.sensors[r.best].previous_frame);
  EXPECT_DOUBLE_EQ(r.sensors[r.best].edge, 400);
  // The frame before (1, 600) is alike in both.
  ASSERT_EQ(r.sensors.size(), 4u);
  EXPECT_FALSE(r.sensors[3].separates());
}

TEST_F(storage_JudgedStepsTest, DeletedEpisodesAndRemovedEntriesAreNotRead) {
  Episode(ActionId::kWalkForward, 350, true);
  Episode(ActionId::kTurnLeft, 450, false);
  ASSERT_EQ(Reports().size(), 1u);
  // Striking the scolded episode leaves one side.
  ASSERT_TRUE(store_->Flush().ok());
  auto episodes = store_->Episodes();
  ASSERT_TRUE(episodes.ok());
  ASSERT_EQ(episodes->size(), 2u);
  ASSERT_TRUE(rec_->DeleteEpisode((*episodes)[1].id).ok());
  JudgedStepStats stats;
  EXPECT_TRUE(Reports(&stats).empty());
  EXPECT_EQ(stats.judgements, 1u);
  EXPECT_EQ(stats.skipped, 1u);
  // A removed entry starts afresh: one scolding after it is one-sided.
  uint64_t id = 0;
  for (const learning::RewardEntry& e : rec_->learner().reward_model().List()) {
    if (e.kind == learning::RewardKind::kPositiveFinal) id = e.id;
  }
  ASSERT_NE(id, 0u);
  ASSERT_TRUE(rec_->RemoveRewardEntry(id).ok());
  Episode(ActionId::kTurnLeft, 450, false);
  EXPECT_TRUE(Reports().empty());
}

TEST_F(storage_JudgedStepsTest, AFrameThatDoesNotFitIsNamed) {
  learning::AmbiguityFinder finder(learning::RewardOptions{}, 2);
  JudgedStepReader reader(&finder, learning::ActionSet());
  LogRecord frame;
  frame.seq = 5;
  frame.episode = 1;
  frame.raw = {1};
  ASSERT_TRUE(reader.Add(frame).ok());
  LogRecord praise;
  praise.seq = 6;
  praise.episode = 1;
  praise.kind = RecordKind::kPraise;
  praise.target = 1;
  Status s = reader.Add(praise);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), ::testing::HasSubstr("record 6"));
}

}  // namespace
}  // namespace aibo::storage
