#include "rcode_bridge/sim/sim_control.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <memory>

namespace aibo::sim {
namespace {

using std::chrono::steady_clock;

// A real clock the test moves by hand.
struct FakeClock {
  steady_clock::time_point t{};
  SimControlOptions Options(double speed) {
    SimControlOptions o;
    o.speed = speed;
    o.now = [this] { return t; };
    return o;
  }
};

WorldOptions Quiet() {
  WorldOptions o;
  o.noise = NoiseOptions{}.Scaled(0.0);
  return o;
}

TEST(SimControlTest, RealTimeScaledBySpeed) {
  FakeClock clock;
  SimControl c(Quiet(), clock.Options(4.0));
  EXPECT_EQ(c.GetGroundTruth()->sim_time_ms, 0);
  clock.t += std::chrono::milliseconds(1500);
  EXPECT_EQ(c.GetGroundTruth()->sim_time_ms, 6000);
}

TEST(SimControlTest, ActionsProgressWithTheRealClock) {
  FakeClock clock;
  SimControl c(Quiet(), clock.Options(1.0));
  ASSERT_TRUE(c.WithWorld([](World& w) { return w.Enqueue(Action::Walk(0, 100)); }).ok());
  clock.t += std::chrono::milliseconds(1199);
  EXPECT_EQ(c.WithWorldForRead([](World& w) { return w.ReadSensor(Sensor::kWait); }), 1);
  clock.t += std::chrono::milliseconds(1);
  EXPECT_EQ(c.WithWorldForRead([](World& w) { return w.ReadSensor(Sensor::kWait); }), 0);
}

TEST(SimControlTest, MaxSpeedFinishesActionsWhenTheClientReads) {
  FakeClock clock;
  SimControl c(Quiet(), clock.Options(0.0));
  ASSERT_TRUE(c.max_speed());
  ASSERT_TRUE(c.WithWorld([](World& w) { return w.Enqueue(Action::Walk(0, 100)); }).ok());
  ASSERT_TRUE(c.WithWorld([](World& w) { return w.Enqueue(Action::Sit()); }).ok());
  // Commands alone do not move time; the real clock is irrelevant.
  clock.t += std::chrono::hours(1);
  EXPECT_EQ(c.WithWorld([](World& w) { return w.pending_actions(); }), 2);
  EXPECT_EQ(c.WithWorldForRead([](World& w) { return w.ReadSensor(Sensor::kWait); }), 0);
  EXPECT_EQ(c.GetGroundTruth()->sim_time_ms, 1200 + 2000);
  EXPECT_EQ(c.GetGroundTruth()->posture, Posture::kSitting);
  // With nothing pending a read idles a little, so the lab still moves on.
  c.WithWorldForRead([](World& w) { return w.ReadSensor(Sensor::kDistance); });
  EXPECT_EQ(c.GetGroundTruth()->sim_time_ms, 3200 + 100);
}

TEST(SimControlTest, ControlCallsReachTheWorld) {
  SimControl c(Quiet(), SimControlOptions{.speed = 0.0});
  ASSERT_TRUE(c.Say(37).ok());
  EXPECT_EQ(c.Say(99).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(c.Touch(TouchKind::kHeadPat).ok());
  ASSERT_TRUE(c.Touch(TouchKind::kBackPress).ok());
  c.WithWorld([](World& w) {
    EXPECT_EQ(w.ReadSensor(Sensor::kAuVoiceId), 37);
    EXPECT_EQ(w.ReadSensor(Sensor::kHeadPat), 1);
    EXPECT_EQ(w.ReadSensor(Sensor::kHeadHit), 0);
    EXPECT_EQ(w.ReadSensor(Sensor::kBackOn), 1);
  });
  ASSERT_TRUE(c.PlaceBall({700, 900}).ok());
  EXPECT_DOUBLE_EQ(c.GetGroundTruth()->ball.y_mm, 900);
  ASSERT_TRUE(c.RemoveBall().ok());
  EXPECT_FALSE(c.GetGroundTruth()->ball_present);
  ASSERT_TRUE(
      c.Reset(ResetRequest{.robot_pose = Pose{100, 200, 0}, .reset_yard = true}).ok());
  const GroundTruth g = *c.GetGroundTruth();
  EXPECT_TRUE(g.ball_present);
  EXPECT_DOUBLE_EQ(g.ball.x_mm, 1100);
  EXPECT_DOUBLE_EQ(g.pose.x_mm, 100);
  EXPECT_EQ(c.Reset(ResetRequest{.robot_pose = Pose{NAN, 0, 0}}).code(),
            StatusCode::kInvalidArgument);
}

TEST(SimControlTest, NoiseAndBusyLabAreValidated) {
  SimControl c(Quiet(), SimControlOptions{.speed = 0.0});
  NoiseOptions bad;
  bad.turn_sigma = -1;
  EXPECT_EQ(c.SetNoise(bad).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(c.SetNoise(NoiseOptions{}).ok());
  BusyLabOptions b;
  b.ball_moves_per_minute = NAN;
  EXPECT_EQ(c.SetBusyLab(b).code(), StatusCode::kInvalidArgument);
  b = BusyLabOptions{
      .enabled = true, .ball_moves_per_minute = 0, .false_voices_per_minute = 60};
  ASSERT_TRUE(c.SetBusyLab(b).ok());
  c.WithWorld([](World& w) { w.Advance(60 * 1000); });
  c.WithWorld([](World& w) { EXPECT_EQ(w.ReadSensor(Sensor::kAuVoice), 1); });
}

}  // namespace
}  // namespace aibo::sim
