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

int ReadWait(SimControl& c) {
  return c.WithWorldForRead([](World& w) { return w.ReadSensor(Sensor::kWait); });
}

TEST(SimControlTest, LockstepHoldsEachActionUntilItIsReleased) {
  FakeClock clock;
  SimControl c(Quiet(), clock.Options(0.0));
  auto on = c.Lockstep(true, false);
  ASSERT_TRUE(on.ok()) << on.status().ToString();
  EXPECT_TRUE(on->enabled);
  EXPECT_FALSE(on->action_held);  // nothing pending yet
  // A release with nothing pending is nothing, and a read still idles.
  EXPECT_FALSE(c.Lockstep(true, true)->released);
  c.WithWorldForRead([](World& w) { return w.ReadSensor(Sensor::kDistance); });
  EXPECT_EQ(c.GetGroundTruth()->sim_time_ms, 100);

  ASSERT_TRUE(c.WithWorld([](World& w) { return w.Enqueue(Action::Walk(0, 100)); }).ok());
  for (int i = 0; i < 3; ++i) EXPECT_EQ(ReadWait(c), 1) << "read " << i;
  auto truth = c.GetGroundTruth();
  EXPECT_EQ(truth->sim_time_ms, 100) << "held: time stands still";
  EXPECT_EQ(truth->pose.y_mm, Quiet().robot.start_pose.y_mm);
  EXPECT_TRUE(truth->action_held);

  auto released = c.Lockstep(true, true);
  ASSERT_TRUE(released.ok());
  EXPECT_TRUE(released->released);
  EXPECT_FALSE(released->action_held);
  EXPECT_EQ(released->sim_time_ms, 100);
  EXPECT_EQ(ReadWait(c), 0);
  EXPECT_EQ(c.GetGroundTruth()->sim_time_ms, 100 + 1200);
  EXPECT_FALSE(c.GetGroundTruth()->action_held);

  // A release is for the actions pending then: the next action is held again.
  ASSERT_TRUE(c.WithWorld([](World& w) { return w.Enqueue(Action::Sit()); }).ok());
  EXPECT_EQ(ReadWait(c), 1);
  EXPECT_EQ(c.GetGroundTruth()->posture, Posture::kStanding);
  auto state = c.Lockstep(true, true);
  EXPECT_EQ(state->completions, 1u);
  EXPECT_EQ(ReadWait(c), 0);
  EXPECT_EQ(c.GetGroundTruth()->posture, Posture::kSitting);
  EXPECT_EQ(c.Lockstep(true, false)->completions, 2u);

  // STOP drops a released action, and its release with it.
  ASSERT_TRUE(c.WithWorld([](World& w) { return w.Enqueue(Action::Stand()); }).ok());
  EXPECT_TRUE(c.Lockstep(true, true)->released);
  c.WithWorld([](World& w) { w.ClearActions(); });
  EXPECT_FALSE(c.Lockstep(true, false)->released);
  ASSERT_TRUE(c.WithWorld([](World& w) { return w.Enqueue(Action::Stand()); }).ok());
  EXPECT_EQ(ReadWait(c), 1) << "the stopped action's release let a later one through";
  // So does a Reset.
  EXPECT_TRUE(c.Lockstep(true, true)->released);
  ASSERT_TRUE(c.Reset({}).ok());
  ASSERT_TRUE(c.WithWorld([](World& w) { return w.Enqueue(Action::Sit()); }).ok());
  EXPECT_EQ(ReadWait(c), 1);
  EXPECT_EQ(c.Lockstep(true, false)->completions, 2u);

  // Off: actions finish at the next read again.
  auto off = c.Lockstep(false, false);
  ASSERT_TRUE(off.ok());
  EXPECT_FALSE(off->enabled);
  EXPECT_EQ(ReadWait(c), 0);
  EXPECT_FALSE(c.GetGroundTruth()->action_held);
}

TEST(SimControlTest, LockstepNeedsMaxSpeed) {
  FakeClock clock;
  SimControl c(Quiet(), clock.Options(2.5));
  auto s = c.Lockstep(true, false);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(
      s.status().message(),
      "lockstep needs max speed (aibo-sim --speed max); this one runs at speed 2.5");
  // Nothing changed: actions follow the clock as before.
  ASSERT_TRUE(c.WithWorld([](World& w) { return w.Enqueue(Action::Walk(0, 100)); }).ok());
  clock.t += std::chrono::milliseconds(480);
  EXPECT_EQ(ReadWait(c), 0);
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
