#include "learning/ambiguity.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <vector>

namespace aibo::learning {
namespace {

using ::testing::HasSubstr;

// Pink_Ball 0/1 and Distance 100..900 in the thesis's bins (300, 500, 700),
// a memory of one action, over sit_down and walk_forward.
StateSpace YardSpace() {
  std::vector<SensorSpec> sensors;
  sensors.push_back({"Pink_Ball", Discretizer::Integer(0, 1).value(), std::nullopt});
  sensors.push_back(
      {"Distance", Discretizer::Edges(100, 900, {300, 500, 700}).value(), std::nullopt});
  ActionSet actions =
      ActionSet::Create({ActionId::kSitDown, ActionId::kWalkForward}).value();
  return StateSpace::Create(std::move(sensors), actions, 1).value();
}

struct Yard {
  StateSpace space = YardSpace();
  RewardModel model;
  AmbiguityFinder finder{RewardOptions{}, 2};

  // The state (ball, distance) with sit_down remembered.
  StateKey SatAt(double ball, double distance) {
    ShortTermMemory m(1);
    m.Push(space.actions().IndexOf(ActionId::kSitDown));
    const double raw[] = {ball, distance};
    return space.Encode(raw, m).value();
  }
  // Feedback at (ball, distance) after walking forward and sitting down, as the
  // learner records it and as the log shows it.
  void Judge(double ball, double distance, bool positive, uint64_t episode,
             std::vector<double> before = {}) {
    const TransitionKey key{true, 0, space.actions().IndexOf(ActionId::kSitDown),
                            SatAt(ball, distance)};
    model.RecordFinal(key, positive);
    JudgedStep step{key,
                    positive,
                    episode,
                    {ball, distance},
                    std::move(before),
                    {ActionId::kWalkForward, ActionId::kSitDown}};
    ASSERT_TRUE(finder.Add(step).ok());
  }
};

TEST(AmbiguityTest, DistanceInOneBinSeparatesPraiseFromScolding) {
  Yard y;
  y.Judge(1, 350, true, 1);
  y.Judge(1, 450, false, 2);
  y.Judge(1, 340, true, 3);
  y.Judge(1, 480, false, 4);
  ASSERT_EQ(y.SatAt(1, 350), y.SatAt(1, 450));  // one bin: 300-499

  std::vector<AmbiguityReport> reports = y.finder.Reports(y.space, y.model);
  ASSERT_EQ(reports.size(), 1u);
  const AmbiguityReport& r = reports[0];
  EXPECT_EQ(r.entry.id, 1u);
  EXPECT_EQ(r.entry.key.state, y.SatAt(1, 350));
  EXPECT_EQ(r.praised, 2u);
  EXPECT_EQ(r.scolded, 2u);
  ASSERT_TRUE(r.decoded);
  EXPECT_EQ(r.bins, (std::vector<int>{1, 1}));
  EXPECT_EQ(r.memory, std::vector<ActionId>{ActionId::kSitDown});
  EXPECT_EQ(r.praised_history.episode, 3u);  // the latest of each
  EXPECT_EQ(r.scolded_history.episode, 4u);
  EXPECT_EQ(r.praised_history.actions,
            (std::vector<ActionId>{ActionId::kWalkForward, ActionId::kSitDown}));

  // Without frames before, only the judged frame's two sensors.
  ASSERT_EQ(r.sensors.size(), 2u);
  const SensorSeparation& ball = r.sensors[0];
  EXPECT_EQ(ball.name, "Pink_Ball");
  EXPECT_FALSE(ball.separates());
  const SensorSeparation& d = r.sensors[1];
  EXPECT_EQ(d.name, "Distance");
  EXPECT_EQ(d.order, SensorSeparation::Order::kPraisedBelow);
  EXPECT_EQ(d.praised_min, 340);
  EXPECT_EQ(d.praised_max, 350);
  EXPECT_EQ(d.scolded_min, 450);
  EXPECT_EQ(d.scolded_max, 480);
  EXPECT_DOUBLE_EQ(d.edge, 400);            // (350 + 450) / 2
  EXPECT_DOUBLE_EQ(d.margin, 100.0 / 800);  // gap over the range 100..900
  EXPECT_EQ(r.best, 1);
  EXPECT_THAT(r.text, HasSubstr("Distance separates them"));
  EXPECT_THAT(r.text, HasSubstr("a bin edge at 400"));
  EXPECT_THAT(r.text, HasSubstr("praised after: walk_forward, sit_down (episode 3)"));
}

TEST(AmbiguityTest, OverlappingValuesSeparateNothing) {
  Yard y;
  y.Judge(1, 350, true, 1);
  y.Judge(1, 450, false, 2);
  y.Judge(1, 460, true, 3);  // praised above a scolded value too
  std::vector<AmbiguityReport> reports = y.finder.Reports(y.space, y.model);
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_EQ(reports[0].best, -1);
  EXPECT_FALSE(reports[0].sensors[1].separates());
  EXPECT_THAT(reports[0].text, HasSubstr("No sensor separates them"));
}

TEST(AmbiguityTest, PraisedAboveGivesTheEdgeBetweenTheClosestValues) {
  SensorSeparation s;
  s.praised_min = 20;
  s.praised_max = 30;
  s.scolded_min = 0;
  s.scolded_max = 10;
  Separate(100, &s);
  EXPECT_EQ(s.order, SensorSeparation::Order::kPraisedAbove);
  EXPECT_DOUBLE_EQ(s.edge, 15);
  EXPECT_DOUBLE_EQ(s.margin, 0.1);
  // Without a configured range, the values' own range: 10 / 30.
  Separate(0, &s);
  EXPECT_DOUBLE_EQ(s.margin, 10.0 / 30);
}

TEST(AmbiguityTest, EntriesJudgedOneWayAreNotReported) {
  Yard y;
  y.Judge(1, 350, true, 1);
  y.Judge(1, 340, true, 2);
  y.Judge(0, 800, false, 3);  // another state
  EXPECT_TRUE(y.finder.Reports(y.space, y.model).empty());
  EXPECT_EQ(y.finder.judgements(), 3u);
}

TEST(AmbiguityTest, TheFrameBeforeCanBeTheSensorThatDiffered) {
  Yard y;
  // The judged frames are alike; where the robot came from differs.
  y.Judge(1, 400, true, 1, {0, 800});
  y.Judge(1, 400, false, 2, {0, 200});
  std::vector<AmbiguityReport> reports = y.finder.Reports(y.space, y.model);
  ASSERT_EQ(reports.size(), 1u);
  const AmbiguityReport& r = reports[0];
  ASSERT_EQ(r.sensors.size(), 4u);
  ASSERT_EQ(r.best, 3);
  EXPECT_TRUE(r.sensors[3].previous_frame);
  EXPECT_EQ(r.sensors[3].name, "Distance");
  EXPECT_EQ(r.sensors[3].order, SensorSeparation::Order::kPraisedAbove);
  EXPECT_DOUBLE_EQ(r.sensors[3].edge, 500);
  EXPECT_THAT(r.text, HasSubstr("Distance (the frame before) separates them"));
}

TEST(AmbiguityTest, ARemovedEntryIsForgottenAndARemovedOneNotReported) {
  Yard y;
  y.Judge(1, 350, true, 1);
  y.Judge(1, 450, false, 2);
  const TransitionKey key{true, 0, y.space.actions().IndexOf(ActionId::kSitDown),
                          y.SatAt(1, 350)};
  // Removed from the model: not reported, though the finder still has it.
  RewardModel empty;
  EXPECT_TRUE(y.finder.Reports(y.space, empty).empty());
  // Forgotten: judgements start afresh.
  y.finder.Forget(key);
  y.Judge(1, 350, true, 3);
  EXPECT_TRUE(y.finder.Reports(y.space, y.model).empty());
}

TEST(AmbiguityTest, HistoriesKeepTheirLastActions) {
  Yard y;
  const TransitionKey key{false, 0, -1, y.SatAt(1, 350)};
  y.model.RecordFinal(key, true);
  y.model.RecordFinal(key, false);
  std::vector<ActionId> long_history(AmbiguityFinder::kMaxHistory + 5,
                                     ActionId::kWalkForward);
  long_history.back() = ActionId::kSitDown;
  ASSERT_TRUE(y.finder.Add({key, true, 1, {1, 350}, {}, long_history}).ok());
  ASSERT_TRUE(y.finder.Add({key, false, 2, {1, 450}, {}, {ActionId::kSitDown}}).ok());
  std::vector<AmbiguityReport> reports = y.finder.Reports(y.space, y.model);
  ASSERT_EQ(reports.size(), 1u);
  ASSERT_EQ(reports[0].praised_history.actions.size(), AmbiguityFinder::kMaxHistory);
  EXPECT_EQ(reports[0].praised_history.actions.back(), ActionId::kSitDown);
}

TEST(AmbiguityTest, MalformedValuesAreRefusedNamingTheEpisode) {
  AmbiguityFinder finder(RewardOptions{}, 2);
  JudgedStep step;
  step.episode = 7;
  step.raw = {1};
  Status s = finder.Add(step);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("episode 7"));
  EXPECT_THAT(s.message(), HasSubstr("1 sensor values"));
  step.raw = {1, std::nan("")};
  EXPECT_EQ(finder.Add(step).code(), StatusCode::kInvalidArgument);
  step.raw = {1, 350};
  step.previous_raw = {1, 2, 3};
  EXPECT_THAT(finder.Add(step).message(), HasSubstr("frame before"));
  EXPECT_EQ(finder.judgements(), 0u);
}

}  // namespace
}  // namespace aibo::learning
