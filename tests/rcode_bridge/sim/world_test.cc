#include "rcode_bridge/sim/world.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

namespace aibo::sim {
namespace {

// A noiseless 1500 x 1500 yard without a ball unless a test places one.
WorldOptions Quiet() {
  WorldOptions o;
  o.noise = NoiseOptions{}.Scaled(0.0);
  o.ball.reset();
  return o;
}

void Put(World& w, double x, double y, double heading, double pan = 0, double tilt = 0) {
  ASSERT_TRUE(w.ResetRobot(Pose{x, y, heading}).ok());
  if (pan != 0 || tilt != 0) {
    ASSERT_TRUE(w.Enqueue(Action::MoveHead(pan, tilt)).ok());
    w.RunUntilIdle();
  }
}

// Runs `action` (after whatever is queued) until the robot is idle; where it
// left the robot and the ball.
GroundTruth AfterRunning(World& w, const Action& action) {
  EXPECT_TRUE(w.Enqueue(action).ok());
  w.RunUntilIdle();
  return w.GetGroundTruth();
}

// The head pat, head hit, back and voice flags, in that order.
std::vector<int> TouchAndVoiceFlags(World& w) {
  return {w.ReadSensor(Sensor::kHeadPat), w.ReadSensor(Sensor::kHeadHit),
          w.ReadSensor(Sensor::kBackOn), w.ReadSensor(Sensor::kAuVoice)};
}

// Ball on the floor at ground distance d from the camera, h degrees left of
// the camera axis, for a robot at (750, 400) facing the back wall.
Point BallAt(double d, double h_deg) {
  const double a = (90.0 + h_deg) * std::numbers::pi / 180.0;
  return Point{750.0 + d * std::cos(a), 500.0 + d * std::sin(a)};
}

TEST(WorldGeometryTest, DistanceToBackWallAhead) {
  World w(Quiet());
  Put(w, 750, 1000, 90);  // camera 100 mm ahead: y = 1100, wall at 1500
  EXPECT_NEAR(w.TrueDistanceMm(), 400.0, 1e-6);
  EXPECT_EQ(w.ReadSensor(Sensor::kDistance), 400);
}

TEST(WorldGeometryTest, DistanceToSideWalls) {
  World w(Quiet());
  Put(w, 500, 750, 180);
  EXPECT_EQ(w.ReadSensor(Sensor::kDistance), 400);
  Put(w, 1200, 750, 0);
  EXPECT_EQ(w.ReadSensor(Sensor::kDistance), 200);
}

TEST(WorldGeometryTest, DistanceFollowsHeadPan) {
  World w(Quiet());
  // Heading 90, pan -45: the ray runs at 45 degrees from (1000, 1100); the
  // back wall is 400 mm away in y, so 400 * sqrt(2) along the ray.
  Put(w, 1000, 1000, 90, -45, 0);
  EXPECT_NEAR(w.TrueDistanceMm(), 400.0 * std::sqrt(2.0), 1e-6);
  EXPECT_EQ(w.ReadSensor(Sensor::kDistance), 566);
}

TEST(WorldGeometryTest, OpenSideReadsTheMaximum) {
  World w(Quiet());
  Put(w, 750, 750, -90);
  EXPECT_TRUE(std::isinf(w.TrueDistanceMm()));
  EXPECT_EQ(w.ReadSensor(Sensor::kDistance), 900);
}

TEST(WorldGeometryTest, CloseWallReadsTheMinimum) {
  World w(Quiet());
  Put(w, 750, 1380, 90);  // camera 20 mm from the wall
  EXPECT_NEAR(w.TrueDistanceMm(), 20.0, 1e-6);
  EXPECT_EQ(w.ReadSensor(Sensor::kDistance), 100);
}

TEST(WorldGeometryTest, TiltedHeadSeesTheFloor) {
  World w(Quiet());
  Put(w, 750, 750, -90, 0, -30);  // camera 190 mm high, floor at 190 / sin 30
  EXPECT_NEAR(w.TrueDistanceMm(), 380.0, 1e-6);
  EXPECT_EQ(w.ReadSensor(Sensor::kDistance), 380);
}

TEST(WorldGeometryTest, IrRayHitsTheBall) {
  World w(Quiet());
  ASSERT_TRUE(w.PlaceBall({750, 800}).ok());
  // Camera at (750, 500, 190) looking down at the ball centre (750, 800, 40).
  const double tilt = std::atan2(40.0 - 190.0, 300.0) * 180.0 / std::numbers::pi;
  Put(w, 750, 400, 90, 0, tilt);
  EXPECT_NEAR(w.TrueDistanceMm(), std::hypot(300.0, 150.0) - 40.0, 0.5);
}

TEST(WorldGeometryTest, WallHeightLetsRayPassAbove) {
  WorldOptions o = Quiet();
  o.yard.wall_height_mm = 200;
  World w(o);
  Put(w, 750, 1100, 90, 0, 20);  // at 300 mm ahead the ray is 190 + 109 mm high
  EXPECT_TRUE(std::isinf(w.TrueDistanceMm()));
  Put(w, 750, 1100, 90, 0, 0);
  EXPECT_NEAR(w.TrueDistanceMm(), 300.0, 1e-6);
}

TEST(WorldBallTest, HorizontalFieldOfViewEdges) {
  World w(Quiet());
  for (const double h : {-20.9, -20.4, 0.0, 20.4, 20.9}) {
    ASSERT_TRUE(w.PlaceBall(BallAt(500, h)).ok());
    Put(w, 750, 400, 90);
    const BallView v = w.ViewOfBall();
    EXPECT_TRUE(v.visible) << h;
    EXPECT_NEAR(v.h_deg, h, 1e-6);
    EXPECT_EQ(w.ReadSensor(Sensor::kPinkBallH), static_cast<int>(std::lround(h)));
  }
  for (const double h : {-21.5, 21.5, 90.0, 180.0}) {
    ASSERT_TRUE(w.PlaceBall(BallAt(500, h)).ok());
    Put(w, 750, 400, 90);
    EXPECT_FALSE(w.ViewOfBall().in_field_of_view) << h;
    EXPECT_FALSE(w.ViewOfBall().visible) << h;
    EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 0) << h;
    EXPECT_EQ(w.ReadSensor(Sensor::kPinkBallD), 0) << h;
  }
}

TEST(WorldBallTest, HeadPanBringsTheBallIntoView) {
  World w(Quiet());
  ASSERT_TRUE(w.PlaceBall(BallAt(500, -40)).ok());
  Put(w, 750, 400, 90);
  EXPECT_FALSE(w.ViewOfBall().visible);
  Put(w, 750, 400, 90, -40, 0);
  EXPECT_TRUE(w.ViewOfBall().visible);
  EXPECT_NEAR(w.ViewOfBall().h_deg, 0.0, 1e-6);
}

TEST(WorldBallTest, VerticalFieldOfViewEdges) {
  World w(Quiet());
  ASSERT_TRUE(w.PlaceBall(BallAt(500, 0)).ok());
  const double elevation =
      std::atan2(40.0 - 190.0, 500.0) * 180.0 / std::numbers::pi;  // -16.7
  Put(w, 750, 400, 90, 0, 9);                                      // V = -25.7
  EXPECT_TRUE(w.ViewOfBall().visible);
  EXPECT_NEAR(w.ViewOfBall().v_deg, elevation - 9, 1e-6);
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBallV), -26);
  Put(w, 750, 400, 90, 0, 10);  // V = -26.7
  EXPECT_FALSE(w.ViewOfBall().visible);
}

TEST(WorldBallTest, DistanceRange) {
  World w(Quiet());
  ASSERT_TRUE(w.PlaceBall(BallAt(900, 0)).ok());
  Put(w, 750, 400, 90);
  const double d = std::hypot(900.0, 150.0);
  EXPECT_TRUE(w.ViewOfBall().visible);
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBallD), static_cast<int>(std::lround(d)));
  ASSERT_TRUE(w.PlaceBall(BallAt(1090, 0)).ok());  // 1100 mm from the camera
  EXPECT_FALSE(w.ViewOfBall().in_range);
  EXPECT_FALSE(w.ViewOfBall().visible);
}

TEST(WorldBallTest, WallBlocksTheLineOfSight) {
  World w(Quiet());
  ASSERT_TRUE(w.PlaceBall({300, 750}).ok());
  Put(w, -300, 750, 0);  // outside, beside the left wall, facing the ball
  const BallView v = w.ViewOfBall();
  EXPECT_TRUE(v.in_field_of_view);
  EXPECT_TRUE(v.in_range);
  EXPECT_FALSE(v.line_of_sight);
  EXPECT_FALSE(v.visible);
  Put(w, 750, -300, 90);  // outside the open side: nothing in between
  ASSERT_TRUE(w.PlaceBall({750, 300}).ok());
  EXPECT_TRUE(w.ViewOfBall().visible);
}

TEST(WorldBallTest, PinkBallIsLatchedUntilCleared) {
  World w(Quiet());
  ASSERT_TRUE(w.PlaceBall(BallAt(500, 0)).ok());
  Put(w, 750, 400, 90);
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 1);
  ASSERT_TRUE(w.Enqueue(Action::MoveHead(43, 0)).ok());
  w.RunUntilIdle();
  EXPECT_FALSE(w.ViewOfBall().visible);
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 1);   // seen since the last clear
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBallD), 0);  // but not in view now
  w.ClearSensors();
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 0);
}

TEST(WorldBallTest, BallSweptPastDuringAHeadMoveIsLatched) {
  World w(Quiet());
  ASSERT_TRUE(w.PlaceBall(BallAt(500, 0)).ok());
  Put(w, 750, 400, 90, 43, 0);
  w.ClearSensors();
  ASSERT_TRUE(w.Enqueue(Action::MoveHead(-82, 0)).ok());  // sweeps across the ball
  w.RunUntilIdle();
  EXPECT_FALSE(w.ViewOfBall().visible);
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 1);
}

TEST(WorldSensorTest, TouchAndVoiceFlagsLatch) {
  World w(Quiet());
  EXPECT_EQ(w.ReadSensor(Sensor::kHeadPat), 0);
  w.PatHead();
  w.HitHead();
  w.PressBack();
  ASSERT_TRUE(w.Say(37).ok());
  w.Advance(5000);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(TouchAndVoiceFlags(w), (std::vector<int>{1, 1, 1, 1}));
    EXPECT_EQ(w.ReadSensor(Sensor::kAuVoiceId), 37);
  }
  w.ClearSensors();
  EXPECT_EQ(TouchAndVoiceFlags(w), (std::vector<int>{0, 0, 0, 0}));
  EXPECT_EQ(w.ReadSensor(Sensor::kAuVoiceId), 37);  // the id is a value, not a flag
}

TEST(WorldSensorTest, AutoResetClearsOnRead) {
  World w(Quiet());
  w.set_auto_reset(true);
  w.PatHead();
  ASSERT_TRUE(w.Say(5).ok());
  EXPECT_EQ(w.ReadSensor(Sensor::kHeadPat), 1);
  EXPECT_EQ(w.ReadSensor(Sensor::kHeadPat), 0);
  EXPECT_EQ(w.ReadSensor(Sensor::kAuVoice), 1);
  EXPECT_EQ(w.ReadSensor(Sensor::kAuVoice), 0);
  w.PatHead();
  EXPECT_EQ(w.ReadSensor(Sensor::kHeadPat), 1);
}

TEST(WorldSensorTest, AutoResetOnPinkBallKeepsReportingABallInView) {
  World w(Quiet());
  w.set_auto_reset(true);
  ASSERT_TRUE(w.PlaceBall(BallAt(500, 0)).ok());
  Put(w, 750, 400, 90);
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 1);
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 1);  // still in view
  ASSERT_TRUE(w.Enqueue(Action::MoveHead(43, 0)).ok());
  w.RunUntilIdle();
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 1);  // latched during the move
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 0);
}

TEST(WorldSensorTest, VoiceIdOutOfRangeIsRefused) {
  World w(Quiet());
  EXPECT_EQ(w.Say(70).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(w.Say(-1).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(w.ReadSensor(Sensor::kAuVoice), 0);
}

TEST(WorldSensorTest, HourFollowsTheClock) {
  WorldOptions o = Quiet();
  o.clock_start_s = 23 * 3600 + 30 * 60;
  World w(o);
  EXPECT_EQ(w.ReadSensor(Sensor::kHour), 23);
  EXPECT_EQ(w.ReadSensor(Sensor::kBrightness), 40);  // night
  w.Advance(31 * 60 * 1000);
  EXPECT_EQ(w.ReadSensor(Sensor::kHour), 0);
  w.Advance(7 * 3600 * 1000);
  EXPECT_EQ(w.ReadSensor(Sensor::kBrightness), 150);
}

TEST(WorldSensorTest, SensorNamesRoundTrip) {
  for (const char* name :
       {"Distance", "Pink_Ball", "Pink_Ball_D", "Pink_Ball_H", "Pink_Ball_V", "Head_Pan",
        "Head_Tilt", "Brightness", "Hour", "AU_Voice", "AU_Voice_ID", "Head_Pat",
        "Head_Hit", "Back_ON", "Wait"}) {
    const auto s = SensorByName(name);
    ASSERT_TRUE(s.has_value()) << name;
    EXPECT_EQ(SensorName(*s), name);
  }
  EXPECT_EQ(SensorByName("pink_ball_d"), Sensor::kPinkBallD);
  EXPECT_FALSE(SensorByName("Tail").has_value());
}

TEST(WorldMotionTest, WalkStopsAtTheWallAndCountsACollision) {
  World w(Quiet());
  Put(w, 750, 1200, 90);
  const GroundTruth g = AfterRunning(w, Action::Walk(0, 500));
  EXPECT_EQ(g.collisions, 1);
  EXPECT_LE(g.pose.y_mm, 1500.0 - 110.0 + 1e-6);
  EXPECT_GT(g.pose.y_mm, 1500.0 - 110.0 - 5.0);
  EXPECT_NEAR(g.pose.x_mm, 750.0, 1e-6);
  EXPECT_EQ(w.ReadSensor(Sensor::kDistance), 100);
  // Backing away from the wall is free.
  ASSERT_TRUE(w.Enqueue(Action::Walk(180, 200)).ok());
  w.RunUntilIdle();
  EXPECT_EQ(w.GetGroundTruth().collisions, 1);
  EXPECT_NEAR(w.GetGroundTruth().pose.y_mm, g.pose.y_mm - 200.0, 1e-6);
}

TEST(WorldMotionTest, GroundTruthNamesTheRunningAction) {
  World w(Quiet());
  EXPECT_FALSE(w.GetGroundTruth().running_action.has_value());
  ASSERT_TRUE(w.Enqueue(Action::Turn(90)).ok());
  ASSERT_TRUE(w.Enqueue(Action::Sit()).ok());
  w.Advance(100);
  ASSERT_TRUE(w.GetGroundTruth().running_action.has_value());
  EXPECT_EQ(ActionKindName(*w.GetGroundTruth().running_action), "turn");
  w.RunUntilIdle();
  EXPECT_FALSE(w.GetGroundTruth().running_action.has_value());
  EXPECT_EQ(ActionKindName(Action::Kind::kSearchPinkBall), "search_pink_ball");
}

TEST(WorldMotionTest, SideWallStopsASidewaysWalk) {
  World w(Quiet());
  Put(w, 300, 750, 90);
  ASSERT_TRUE(w.Enqueue(Action::Walk(90, 400)).ok());  // to the left: towards x = 0
  w.RunUntilIdle();
  EXPECT_EQ(w.GetGroundTruth().collisions, 1);
  EXPECT_NEAR(w.GetGroundTruth().pose.x_mm, 110.0, 5.0);
}

TEST(WorldMotionTest, RobotCanLeaveThroughTheOpenSide) {
  World w(Quiet());
  Put(w, 750, 300, -90);
  ASSERT_TRUE(w.GetGroundTruth().in_yard);
  const GroundTruth g = AfterRunning(w, Action::Walk(0, 500));
  EXPECT_EQ(g.collisions, 0);
  EXPECT_NEAR(g.pose.y_mm, -200.0, 1e-6);
  EXPECT_FALSE(g.in_yard);
}

TEST(WorldMotionTest, WalkingIntoTheBallPushesIt) {
  World w(Quiet());
  ASSERT_TRUE(w.PlaceBall({750, 700}).ok());
  Put(w, 750, 400, 90);
  const GroundTruth g = AfterRunning(w, Action::Walk(0, 300));
  EXPECT_EQ(g.collisions, 0);
  EXPECT_NEAR(g.pose.y_mm, 700.0, 1e-6);
  EXPECT_NEAR(g.ball.y_mm, 700.0 + 150.0, 1e-6);  // body radius + ball radius ahead
}

TEST(WorldMotionTest, BallPinnedAgainstTheWallBlocksTheWalk) {
  World w(Quiet());
  ASSERT_TRUE(w.PlaceBall({750, 1400}).ok());
  Put(w, 750, 1100, 90);
  const GroundTruth g = AfterRunning(w, Action::Walk(0, 400));
  EXPECT_EQ(g.collisions, 1);
  EXPECT_NEAR(g.ball.y_mm, 1460.0, 1e-6);  // against the back wall
  EXPECT_LE(g.pose.y_mm, 1460.0 - 150.0 + 1e-6);
}

TEST(WorldMotionTest, TurnAndHeadLimits) {
  World w(Quiet());
  Put(w, 750, 750, 90);
  ASSERT_TRUE(w.Enqueue(Action::Turn(-30)).ok());
  GroundTruth g = AfterRunning(w, Action::MoveHead(90, 120));
  EXPECT_NEAR(g.pose.heading_deg, 60.0, 1e-6);
  EXPECT_DOUBLE_EQ(g.head_pan_deg, 43.0);
  EXPECT_DOUBLE_EQ(g.head_tilt_deg, 90.0);
  ASSERT_TRUE(w.Enqueue(Action::MoveHead(-100, -100)).ok());
  w.RunUntilIdle();
  EXPECT_EQ(w.ReadSensor(Sensor::kHeadPan), -82);
  EXPECT_EQ(w.ReadSensor(Sensor::kHeadTilt), -90);
}

TEST(WorldMotionTest, PostureChangesAndWalkingStandsUpFirst) {
  World w(Quiet());
  Put(w, 750, 750, 90);
  ASSERT_TRUE(w.Enqueue(Action::Sit()).ok());
  w.Advance(1999);
  EXPECT_EQ(w.GetGroundTruth().posture, Posture::kStanding);
  w.Advance(1);
  EXPECT_EQ(w.GetGroundTruth().posture, Posture::kSitting);
  ASSERT_TRUE(w.Enqueue(Action::Lie()).ok());
  w.RunUntilIdle();
  EXPECT_EQ(w.GetGroundTruth().posture, Posture::kLying);
  ASSERT_TRUE(w.Enqueue(Action::Walk(0, 100)).ok());
  // Standing up (2000 ms), walking (1000 ms), settling (200 ms).
  EXPECT_EQ(w.RunUntilIdle(), 3200);
  EXPECT_EQ(w.GetGroundTruth().posture, Posture::kStanding);
  EXPECT_NEAR(w.GetGroundTruth().pose.y_mm, 850.0, 1e-6);
}

TEST(WorldMotionTest, CameraHeightFollowsPosture) {
  World w(Quiet());
  Put(w, 750, 750, -90, 0, -30);
  EXPECT_NEAR(w.TrueDistanceMm(), 380.0, 1e-6);
  ASSERT_TRUE(w.Enqueue(Action::Lie()).ok());
  w.RunUntilIdle();
  EXPECT_NEAR(w.TrueDistanceMm(), 220.0, 1e-6);
}

TEST(WorldActionTest, WaitCountsQueuedAndUnfinishedActions) {
  World w(Quiet());
  EXPECT_EQ(w.ReadSensor(Sensor::kWait), 0);
  ASSERT_TRUE(w.Enqueue(Action::Walk(0, 200)).ok());  // 2000 + 200 ms
  ASSERT_TRUE(w.Enqueue(Action::Turn(45)).ok());      // 1000 + 200 ms
  ASSERT_TRUE(w.Enqueue(Action::Song(2)).ok());       // 4000 ms
  EXPECT_EQ(w.ReadSensor(Sensor::kWait), 3);
  w.Advance(2199);
  EXPECT_EQ(w.ReadSensor(Sensor::kWait), 3);
  w.Advance(1);
  EXPECT_EQ(w.ReadSensor(Sensor::kWait), 2);
  w.Advance(1200);
  EXPECT_EQ(w.ReadSensor(Sensor::kWait), 1);
  EXPECT_EQ(w.GetGroundTruth().last_song_id, 2);
  w.Advance(3999);
  EXPECT_EQ(w.ReadSensor(Sensor::kWait), 1);
  w.Advance(1);
  EXPECT_EQ(w.ReadSensor(Sensor::kWait), 0);
  EXPECT_EQ(w.now_ms(), 7400);
}

TEST(WorldActionTest, ClearActionsEmptiesTheQueue) {
  World w(Quiet());
  Put(w, 750, 400, 90);
  ASSERT_TRUE(w.Enqueue(Action::Walk(0, 400)).ok());
  ASSERT_TRUE(w.Enqueue(Action::Sit()).ok());
  w.Advance(1000);
  w.ClearActions();
  EXPECT_EQ(w.pending_actions(), 0);
  const double y = w.GetGroundTruth().pose.y_mm;
  EXPECT_NEAR(y, 500.0, 1e-6);  // stopped half way
  w.Advance(5000);
  EXPECT_DOUBLE_EQ(w.GetGroundTruth().pose.y_mm, y);
  EXPECT_EQ(w.GetGroundTruth().posture, Posture::kStanding);
}

TEST(WorldActionTest, StopWalkEndsWalksOnly) {
  World w(Quiet());
  Put(w, 750, 400, 90);
  ASSERT_TRUE(w.Enqueue(Action::Walk(0, 400)).ok());
  ASSERT_TRUE(w.Enqueue(Action::Walk(0, 400)).ok());
  ASSERT_TRUE(w.Enqueue(Action::Turn(90)).ok());
  w.Advance(500);
  w.StopWalk();
  EXPECT_EQ(w.pending_actions(), 1);
  w.RunUntilIdle();
  EXPECT_NEAR(w.GetGroundTruth().pose.y_mm, 450.0, 1e-6);
  EXPECT_NEAR(w.GetGroundTruth().pose.heading_deg, 180.0, 1e-6);
}

TEST(WorldActionTest, BadArgumentsAreRefused) {
  World w(Quiet());
  EXPECT_EQ(w.Enqueue(Action::Walk(0, -10)).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(w.Enqueue(Action::Walk(0, 1e6)).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(w.Enqueue(Action::Turn(std::nan(""))).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(w.Enqueue(Action::Song(-1)).code(), StatusCode::kInvalidArgument);
  // A turn whose duration would overflow is refused, naming the angle.
  const Status huge = w.Enqueue(Action::Turn(9e18));
  EXPECT_EQ(huge.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(huge.message(), "turn angle 9e+18 deg is outside -3600..3600 deg");
  EXPECT_EQ(w.Enqueue(Action::Turn(-1e300)).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(w.pending_actions(), 0);
}

TEST(WorldActionTest, SearchFindsTheBallAndStops) {
  World w(Quiet());
  ASSERT_TRUE(w.PlaceBall(BallAt(500, -60)).ok());
  Put(w, 750, 400, 90);
  ASSERT_FALSE(w.ViewOfBall().visible);
  ASSERT_TRUE(w.Enqueue(Action::SearchPinkBall()).ok());
  const SimMillis took = w.RunUntilIdle();
  EXPECT_TRUE(w.ViewOfBall().visible);
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 1);
  EXPECT_LT(w.GetGroundTruth().head_pan_deg, -30.0);
  // Left to 43 first, then right until the ball enters the 21-degree view.
  EXPECT_NEAR(static_cast<double>(took), (43.0 + 43.0 + 39.0) / 120.0 * 1000.0, 20.0);
}

TEST(WorldActionTest, SearchFindsABallCloseByInTheLowerSweep) {
  World w(Quiet());
  ASSERT_TRUE(
      w.PlaceBall(BallAt(200, 10)).ok());  // 200 mm ahead: below the view at tilt 0
  Put(w, 750, 400, 90);
  ASSERT_FALSE(w.ViewOfBall().visible);
  ASSERT_TRUE(w.Enqueue(Action::SearchPinkBall()).ok());
  w.RunUntilIdle();
  EXPECT_TRUE(w.ViewOfBall().visible);
  EXPECT_LT(w.GetGroundTruth().head_tilt_deg, -10.0);
}

TEST(WorldActionTest, SearchGivesUpWithoutABall) {
  World w(Quiet());
  Put(w, 750, 400, 90);
  ASSERT_TRUE(w.Enqueue(Action::SearchPinkBall()).ok());
  EXPECT_EQ(w.pending_actions(), 1);
  const SimMillis took = w.RunUntilIdle();
  EXPECT_EQ(w.pending_actions(), 0);
  EXPECT_GT(took, 3000);
  EXPECT_LT(took, 6000);
  EXPECT_EQ(w.ReadSensor(Sensor::kPinkBall), 0);
  EXPECT_NEAR(w.GetGroundTruth().head_pan_deg, 0.0, 1e-6);
}

TEST(WorldEventTest, ScriptedEventsHappenAtTheirTime) {
  World w(Quiet());
  w.Schedule({5000, ScriptedEvent::Kind::kSay, 37, {}});
  w.Schedule({2000, ScriptedEvent::Kind::kPlaceBall, 0, {100, 100}});
  w.Schedule({6000, ScriptedEvent::Kind::kPatHead, 0, {}});
  w.Advance(4999);
  EXPECT_EQ(w.ReadSensor(Sensor::kAuVoice), 0);
  EXPECT_TRUE(w.GetGroundTruth().ball_present);
  w.Advance(1);
  EXPECT_EQ(w.ReadSensor(Sensor::kAuVoice), 1);
  EXPECT_EQ(w.ReadSensor(Sensor::kAuVoiceId), 37);
  EXPECT_EQ(w.ReadSensor(Sensor::kHeadPat), 0);
  w.Advance(1000);
  EXPECT_EQ(w.ReadSensor(Sensor::kHeadPat), 1);
}

TEST(WorldEventTest, ResetPutsRobotAndBallBack) {
  WorldOptions o = Quiet();
  o.ball = Point{1100, 1150};
  World w(o);
  ASSERT_TRUE(w.PlaceBall({10, 10}).ok());
  ASSERT_TRUE(w.Enqueue(Action::Walk(0, 2000)).ok());
  w.RunUntilIdle();
  ASSERT_EQ(w.GetGroundTruth().collisions, 1);
  w.ResetYard();
  const GroundTruth g = w.GetGroundTruth();
  EXPECT_EQ(g.collisions, 0);
  EXPECT_DOUBLE_EQ(g.pose.y_mm, o.robot.start_pose.y_mm);
  EXPECT_DOUBLE_EQ(g.ball.x_mm, 1100);
  EXPECT_EQ(w.ResetRobot(Pose{std::nan(""), 0, 0}).code(), StatusCode::kInvalidArgument);
  w.RemoveBall();
  EXPECT_FALSE(w.GetGroundTruth().ball_present);
}

// The same calls on two worlds, returning every reading.
std::vector<int> RunScript(WorldOptions o) {
  World w(o);
  std::vector<int> readings;
  const std::vector<Action> actions = {
      Action::Walk(0, 300),  Action::Turn(-30),          Action::SearchPinkBall(),
      Action::Walk(45, 200), Action::MoveHead(-45, -20), Action::Walk(180, 100)};
  for (int round = 0; round < 20; ++round) {
    for (const Action& a : actions) {
      EXPECT_TRUE(w.Enqueue(a).ok());
      w.RunUntilIdle();
      for (const Sensor s :
           {Sensor::kDistance, Sensor::kPinkBall, Sensor::kPinkBallD, Sensor::kPinkBallH,
            Sensor::kAuVoiceId, Sensor::kBrightness}) {
        readings.push_back(w.ReadSensor(s));
      }
    }
  }
  const GroundTruth g = w.GetGroundTruth();
  readings.push_back(static_cast<int>(g.pose.x_mm * 1000));
  readings.push_back(static_cast<int>(g.pose.y_mm * 1000));
  readings.push_back(g.collisions);
  return readings;
}

TEST(WorldDeterminismTest, SameSeedSameRunOtherSeedOtherRun) {
  WorldOptions o;
  o.busy_lab.enabled = true;
  o.busy_lab.ball_moves_per_minute = 2;
  o.busy_lab.false_voices_per_minute = 3;
  o.seed = 42;
  const std::vector<int> a = RunScript(o);
  EXPECT_EQ(a, RunScript(o));
  o.seed = 43;
  EXPECT_NE(a, RunScript(o));
}

TEST(WorldDeterminismTest, ReadingSensorsDoesNotChangeHowTheRobotWalks) {
  WorldOptions o;
  o.seed = 9;
  World quiet_reader(o), busy_reader(o);
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(quiet_reader.Enqueue(Action::Walk(30, 100)).ok());
    ASSERT_TRUE(busy_reader.Enqueue(Action::Walk(30, 100)).ok());
    quiet_reader.RunUntilIdle();
    busy_reader.RunUntilIdle();
    for (int k = 0; k < 5; ++k) busy_reader.ReadSensor(Sensor::kDistance);
  }
  EXPECT_DOUBLE_EQ(quiet_reader.GetGroundTruth().pose.x_mm,
                   busy_reader.GetGroundTruth().pose.x_mm);
  EXPECT_DOUBLE_EQ(quiet_reader.GetGroundTruth().pose.heading_deg,
                   busy_reader.GetGroundTruth().pose.heading_deg);
}

TEST(WorldNoiseTest, NoiseStaysWithinTheThesisRanges) {
  WorldOptions o;
  o.noise = NoiseOptions{}.Scaled(5.0);
  World w(o);
  ASSERT_TRUE(w.PlaceBall(BallAt(150, 0)).ok());
  Put(w, 750, 400, 90, 0, -25);
  for (int i = 0; i < 500; ++i) {
    const int d = w.ReadSensor(Sensor::kDistance);
    EXPECT_GE(d, 100);
    EXPECT_LE(d, 900);
    const int h = w.ReadSensor(Sensor::kPinkBallH);
    EXPECT_GE(h, -21);
    EXPECT_LE(h, 21);
    const int bd = w.ReadSensor(Sensor::kPinkBallD);
    EXPECT_GE(bd, 33);
    EXPECT_LE(bd, 1094);
    const int b = w.ReadSensor(Sensor::kBrightness);
    EXPECT_GE(b, 0);
    EXPECT_LE(b, 255);
  }
}

TEST(WorldNoiseTest, SlipMakesWalksInexact) {
  WorldOptions o;
  o.ball.reset();
  World w(o);
  Put(w, 750, 300, 90);
  const GroundTruth g = AfterRunning(w, Action::Walk(0, 500));
  EXPECT_NE(g.pose.y_mm, 800.0);
  EXPECT_NEAR(g.pose.y_mm, 800.0, 250.0);
}

TEST(WorldBusyLabTest, PeopleMoveTheBallAndTalk) {
  WorldOptions o = Quiet();
  o.ball = Point{1100, 1150};
  o.busy_lab.enabled = true;
  World w(o);
  w.Advance(20 * 60 * 1000);  // 20 minutes: about 10 ball moves, 20 false voices
  EXPECT_EQ(w.ReadSensor(Sensor::kAuVoice), 1);
  const GroundTruth g = w.GetGroundTruth();
  EXPECT_NE(g.ball.x_mm, 1100.0);
  EXPECT_GE(g.ball.x_mm, 150.0);
  EXPECT_LE(g.ball.x_mm, 1350.0);
  World calm(Quiet());
  calm.Advance(20 * 60 * 1000);
  EXPECT_EQ(calm.ReadSensor(Sensor::kAuVoice), 0);
}

}  // namespace
}  // namespace aibo::sim
