#include "clients/joy/pad_interpreter.h"

#include <gtest/gtest.h>

#include "learning/actions.h"

namespace aibo::joy {
namespace {

using learning::ActionId;
using std::chrono::milliseconds;
using Clock = PadInterpreter::Clock;

constexpr int kA = 0, kY = 3, kRightShoulder = 10;

std::vector<std::string> Names(const PadInterpreter::Output& out) {
  std::vector<std::string> v;
  for (const Intent& i : out.intents) v.push_back(IntentName(i));
  return v;
}
using Names_t = std::vector<std::string>;

class PadInterpreterTest : public ::testing::Test {
 protected:
  PadInterpreterTest() : pad_(&mapping_) {}

  // The pad's state at t0 + ms.
  PadInterpreter::Output At(int ms) {
    return pad_.Update(state_, t0_ + milliseconds(ms));
  }
  void Deadman(bool held) { state_.buttons[kButtonLeftShoulder] = held; }
  void LeftStick(double x, double y) {
    state_.axes[kAxisLeftX] = x;
    state_.axes[kAxisLeftY] = y;
  }
  void RightStick(double x, double y) {
    state_.axes[kAxisRightX] = x;
    state_.axes[kAxisRightY] = y;
  }

  JoyMapping mapping_ = DefaultJoyMapping();
  PadInterpreter pad_;
  PadState state_{};
  const Clock::time_point t0_ = Clock::now();
};

TEST_F(PadInterpreterTest, NothingMovesWithoutTheDeadman) {
  LeftStick(0, -1);
  PadInterpreter::Output out = At(0);
  EXPECT_TRUE(out.intents.empty());
  ASSERT_EQ(out.notes.size(), 1u);
  EXPECT_NE(out.notes[0].find("hold leftshoulder"), std::string::npos);
  EXPECT_TRUE(At(600).notes.empty()) << "told once per push";
  EXPECT_TRUE(At(1200).intents.empty());
  state_.buttons[kA] = true;  // sit_down is motion too
  out = At(1300);
  EXPECT_TRUE(out.intents.empty());
  ASSERT_EQ(out.notes.size(), 1u);
  EXPECT_NE(out.notes[0].find("to sit_down"), std::string::npos);
}

TEST_F(PadInterpreterTest, AHeldDirectionAutorepeatsAtTheRate) {
  Deadman(true);
  EXPECT_TRUE(At(0).intents.empty());
  LeftStick(0, -1);
  PadInterpreter::Output out = At(10);
  EXPECT_EQ(Names(out), Names_t{"walk_forward"});
  EXPECT_EQ(out.intents[0].source, "left stick up");
  EXPECT_TRUE(At(20).intents.empty());
  EXPECT_TRUE(At(509).intents.empty());
  EXPECT_EQ(Names(At(510)), Names_t{"walk_forward"});  // 2 Hz
  EXPECT_TRUE(At(1000).intents.empty());
  EXPECT_EQ(Names(At(1010)), Names_t{"walk_forward"});
  // Centred: nothing, and no stop (the robot finishes its step).
  LeftStick(0, 0);
  EXPECT_TRUE(At(1100).intents.empty());
  EXPECT_TRUE(At(2000).intents.empty());
  // Pushed again: at once.
  LeftStick(0, -1);
  EXPECT_EQ(Names(At(2010)), Names_t{"walk_forward"});
}

TEST_F(PadInterpreterTest, AChangeOfDirectionActsAtOnce) {
  const struct {
    double x, y;
    const char* action;
  } kPushes[] = {{0, -1, "walk_forward"},
                 {-1, 0, "turn_left"},
                 {1, 0, "turn_right"},
                 {0.7, 0.7, "walk_backward_right"}};
  Deadman(true);
  int t = 0;  // a new direction every 100 ms
  for (const auto& push : kPushes) {
    LeftStick(push.x, push.y);
    EXPECT_EQ(Names(At(t)), Names_t{push.action}) << "at " << t << " ms";
    t += 100;
  }
}

TEST_F(PadInterpreterTest, AStallGivesOneRepeatNotABurst) {
  Deadman(true);
  LeftStick(0, -1);
  EXPECT_EQ(Names(At(0)), Names_t{"walk_forward"});
  EXPECT_EQ(Names(At(5000)), Names_t{"walk_forward"});
  EXPECT_TRUE(At(5010).intents.empty());
  EXPECT_EQ(Names(At(5500)), Names_t{"walk_forward"});
}

TEST_F(PadInterpreterTest, RateZeroSendsOncePerPush) {
  mapping_.autorepeat_rate = 0;
  Deadman(true);
  LeftStick(0, -1);
  EXPECT_EQ(Names(At(0)), Names_t{"walk_forward"});
  EXPECT_TRUE(At(1000).intents.empty());
  EXPECT_TRUE(At(10000).intents.empty());
}

TEST_F(PadInterpreterTest, TheDeadzoneIsRadial) {
  Deadman(true);
  LeftStick(0, -0.34);
  EXPECT_TRUE(At(0).intents.empty());
  LeftStick(0.24, -0.24);  // 0.34 along the diagonal
  EXPECT_TRUE(At(10).intents.empty());
  LeftStick(0.26, -0.26);  // 0.37
  EXPECT_EQ(Names(At(20)), Names_t{"walk_forward_right"});
  EXPECT_EQ(pad_.DirectionOf(0.0, -0.36), Direction::kUp);
  EXPECT_EQ(pad_.DirectionOf(0.0, 0.0), std::nullopt);
  EXPECT_EQ(pad_.DirectionOf(0.9, -0.3), Direction::kRight);  // 18 degrees off right
  EXPECT_EQ(pad_.DirectionOf(0.9, -0.5), Direction::kUpRight);
  EXPECT_EQ(pad_.DirectionOf(-0.5, 0.9), Direction::kDownLeft);
  EXPECT_EQ(pad_.DirectionOf(-1, 0.1), Direction::kLeft);
}

TEST_F(PadInterpreterTest, AnUnmappedDiagonalActsAsTheNearerNeighbour) {
  mapping_.left_stick.actions[static_cast<int>(Direction::kUpLeft)].reset();
  Deadman(true);
  LeftStick(-0.6, -0.8);  // up-left, more up
  PadInterpreter::Output out = At(0);
  EXPECT_EQ(Names(out), Names_t{"walk_forward"});
  EXPECT_EQ(out.intents[0].source, "left stick up");
  LeftStick(-0.8, -0.6);  // up-left, more left
  EXPECT_EQ(Names(At(10)), Names_t{"turn_left"});
}

TEST_F(PadInterpreterTest, TheLeftStickWins) {
  Deadman(true);
  RightStick(0, 1);
  EXPECT_EQ(Names(At(0)), Names_t{"look_down"});
  LeftStick(0, 1);
  EXPECT_EQ(Names(At(10)), Names_t{"walk_backward"});
  LeftStick(0, 0);
  EXPECT_EQ(Names(At(20)), Names_t{"look_down"});
}

TEST_F(PadInterpreterTest, ReleasingTheDeadmanSendsExactlyOneStop) {
  Deadman(true);
  LeftStick(0, -1);
  EXPECT_EQ(Names(At(0)), Names_t{"walk_forward"});
  Deadman(false);  // the stick still pushed
  PadInterpreter::Output out = At(100);
  EXPECT_EQ(Names(out), Names_t{"stop"});
  EXPECT_NE(out.intents[0].source.find("released"), std::string::npos);
  for (int t = 200; t < 3000; t += 100) EXPECT_TRUE(At(t).intents.empty()) << t;
  LeftStick(0, 0);
  EXPECT_TRUE(At(3100).intents.empty());
  // Held again with the stick centred: nothing; let go again: one stop.
  Deadman(true);
  EXPECT_TRUE(At(3200).intents.empty());
  Deadman(false);
  EXPECT_EQ(Names(At(3300)), Names_t{"stop"});
  EXPECT_TRUE(At(3400).intents.empty());
}

TEST_F(PadInterpreterTest, UnpluggingWhileDrivingSendsExactlyOneStop) {
  Deadman(true);
  LeftStick(0, -1);
  EXPECT_EQ(Names(At(0)), Names_t{"walk_forward"});
  EXPECT_EQ(Names(pad_.Disconnect()), Names_t{"stop"});
  EXPECT_TRUE(pad_.Disconnect().intents.empty());
  // Plugged back in with the dead-man held: a fresh press, no stop.
  EXPECT_EQ(Names(At(100)), Names_t{"walk_forward"});
}

TEST_F(PadInterpreterTest, UnpluggingAfterTheStopSendsNoOther) {
  Deadman(true);
  EXPECT_TRUE(At(0).intents.empty());
  Deadman(false);
  EXPECT_EQ(Names(At(10)), Names_t{"stop"});
  EXPECT_TRUE(pad_.Disconnect().intents.empty());
}

TEST_F(PadInterpreterTest, WithoutADeadmanEverythingDrivesAndUnpluggingStops) {
  mapping_.require_deadman = false;
  LeftStick(0, -1);
  EXPECT_EQ(Names(At(0)), Names_t{"walk_forward"});
  Deadman(true);  // means nothing here
  EXPECT_TRUE(At(100).intents.empty());
  Deadman(false);
  EXPECT_TRUE(At(150).intents.empty());
  EXPECT_EQ(Names(pad_.Disconnect()), Names_t{"stop"});
  EXPECT_EQ(Names(pad_.Disconnect()), Names_t{"stop"}) << "always driving";
}

TEST_F(PadInterpreterTest, ButtonsActOncePerPress) {
  Deadman(true);
  state_.buttons[kA] = true;
  PadInterpreter::Output out = At(0);
  EXPECT_EQ(Names(out), Names_t{"sit_down"});
  EXPECT_EQ(out.intents[0].source, "button a");
  EXPECT_TRUE(At(1000).intents.empty()) << "held: no repeat";
  state_.buttons[kA] = false;
  EXPECT_TRUE(At(1100).intents.empty());
  state_.buttons[kA] = true;
  state_.buttons[kY] = true;
  EXPECT_EQ(Names(At(1200)), (Names_t{"sit_down", "search_pink_ball"}));
}

TEST_F(PadInterpreterTest, FeedbackNeedsNoDeadman) {
  state_.buttons[kRightShoulder] = true;
  EXPECT_EQ(Names(At(0)), Names_t{"praise"});
  state_.axes[kAxisRightTrigger] = 0.4;  // under the threshold
  EXPECT_TRUE(At(10).intents.empty());
  state_.axes[kAxisRightTrigger] = 0.6;
  PadInterpreter::Output out = At(20);
  EXPECT_EQ(Names(out), Names_t{"scold"});
  EXPECT_EQ(out.intents[0].source, "button righttrigger");
  state_.buttons[6] = true;  // start
  state_.buttons[4] = true;  // back
  EXPECT_EQ(Names(At(30)), (Names_t{"episode_done", "stop"}));
}

TEST_F(PadInterpreterTest, ATriggerCanBeTheDeadman) {
  mapping_.deadman = Control{true, kAxisLeftTrigger};
  state_.axes[kAxisLeftTrigger] = 0.9;
  LeftStick(0, -1);
  EXPECT_EQ(Names(At(0)), Names_t{"walk_forward"});
  EXPECT_TRUE(pad_.enabled());
  state_.axes[kAxisLeftTrigger] = 0.2;
  EXPECT_EQ(Names(At(10)), Names_t{"stop"});
  EXPECT_FALSE(pad_.enabled());
}

TEST_F(PadInterpreterTest, ReleaseAndPraiseTogetherStopFirst) {
  Deadman(true);
  LeftStick(0, -1);
  EXPECT_EQ(Names(At(0)), Names_t{"walk_forward"});
  Deadman(false);
  LeftStick(0, 0);
  state_.buttons[kRightShoulder] = true;
  EXPECT_EQ(Names(At(10)), (Names_t{"stop", "praise"}));
}

}  // namespace
}  // namespace aibo::joy
