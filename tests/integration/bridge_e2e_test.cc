// End to end with four real processes: aibod (daemon_harness), aibo-sim,
// rcode-bridge between them, and this test as the teacher on Teleop. Teaches a
// three-action sequence, lets the robot perform it online, and kills the bridge
// mid-episode to check that nothing is learnt across the gap.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "aibo/v1/sim.grpc.pb.h"
#include "common/child_process.h"
#include "tests/integration/daemon_harness.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using std::chrono::milliseconds;

const std::vector<int> kSequence = {kTurnLeft, kWalkForward, kSitDown};

// The next stdout line; "" on EOF or after a generous timeout.
std::string ReadLine(ChildProcess& p) {
  StatusOr<std::string> line = p.ReadLine(std::chrono::seconds(20));
  return line.ok() ? *line : "";
}

// "aibo-sim listening on 127.0.0.1:PORT" -> "127.0.0.1:PORT".
std::string AddressIn(const std::string& line) {
  return line.substr(line.rfind(' ') + 1);
}

class BridgeEndToEndTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(daemon_.ok());
    sim_ = SpawnProgram(AIBO_SIM_BIN,
                        {"--port", "0", "--control-listen", "127.0.0.1:0", "--speed",
                         "max", "--no-ball", "--noise", "0", "--seed", "1"},
                        true);
    ASSERT_NE(sim_, nullptr);
    const std::string rcode = ReadLine(*sim_);
    ASSERT_NE(rcode.find("listening on"), std::string::npos) << rcode;
    robot_address_ = AddressIn(rcode);
    const std::string control = ReadLine(*sim_);
    ASSERT_NE(control.find("control on"), std::string::npos) << control;
    world_ = v1::SimWorld::NewStub(
        grpc::CreateChannel(AddressIn(control), grpc::InsecureChannelCredentials()));
    control_ = v1::Control::NewStub(daemon_.channel());
    StartBridge();
  }
  void TearDown() override {
    ASSERT_NE(bridge_, nullptr);
    ASSERT_NE(sim_, nullptr);
    bridge_->Signal(SIGTERM);
    EXPECT_EQ(bridge_->Wait(), 0);
    sim_->Signal(SIGTERM);
    EXPECT_EQ(sim_->Wait(), 0);
    EXPECT_EQ(daemon_.Stop(), 0);
  }

  void StartBridge() {
    bridge_ = SpawnProgram(RCODE_BRIDGE_BIN,
                           {"--robot", robot_address_, "--aibod", daemon_.address(),
                            "--actions", AIBO_ACTIONS_TOML, "--frame-rate", "20"},
                           false);
    ASSERT_NE(bridge_, nullptr);
  }
  void SetMode(const std::string& mode) {
    const grpc::Status s = SetModeOn(control_.get(), mode);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  v1::StatusReply Status() { return StatusOf(control_.get()); }
  void ResetWorld() {
    grpc::ClientContext ctx;
    v1::ResetRequest req;  // back to the start pose; the seed stays the one given
    v1::SimReply reply;
    ASSERT_TRUE(world_->Reset(&ctx, req, &reply).ok());
  }
  // Skips the frames already queued, then waits for a few more, so the brain's
  // state is the world's as it is now.
  void FreshFrames(FakeDashboard& dash) {
    (void)dash.inbox.WaitFor([](const v1::Event&) { return false; }, milliseconds(100));
    for (int i = 0; i < 3; ++i) {
      ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_frame(); }));
    }
  }
  static bool Linked(const v1::Event& e) { return e.has_link() && e.link().linked(); }

  Daemon daemon_;
  std::unique_ptr<ChildProcess> sim_, bridge_;
  std::string robot_address_;
  std::unique_ptr<v1::SimWorld::Stub> world_;
  std::unique_ptr<v1::Control::Stub> control_;
};

TEST_F(BridgeEndToEndTest, TaughtSequenceIsPerformedOnlineAndSurvivesABridgeRestart) {
  FakeDashboard dash(daemon_.channel());
  ASSERT_TRUE(dash.Next(Linked));
  SetMode("teach");
  FakeTeleop teleop(daemon_.channel());
  ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));

  uint64_t seq = 1;
  for (int episode = 0; episode < 5; ++episode) {
    ResetWorld();
    FreshFrames(dash);
    v1::RewardKind last = v1::REWARD_KIND_NONE;
    for (int action : kSequence) {
      teleop.Command(action, seq++);
      auto step = teleop.Next([](const v1::TeleopUpdate& u) {
        return u.has_step() || u.has_rejected() || u.has_queued();
      });
      ASSERT_TRUE(step);
      ASSERT_TRUE(step->has_step()) << step->DebugString();
      EXPECT_EQ(step->step().action().id(), action);
      last = step->step().reward_kind();
    }
    if (episode == 0) {
      // The first time, the person's praise makes the final state.
      EXPECT_EQ(last, v1::REWARD_KIND_REMOTE_CONTROL);
      teleop.Praise(seq++);
      auto feedback =
          teleop.Next([](const v1::TeleopUpdate& u) { return u.has_feedback(); });
      ASSERT_TRUE(feedback);
      EXPECT_EQ(feedback->feedback().verdict(), v1::REWARD_KIND_POSITIVE_FINAL);
    } else {
      // From then on the robot recognises the final state it reached.
      EXPECT_EQ(last, v1::REWARD_KIND_POSITIVE_FINAL);
    }
  }
  EXPECT_EQ(Status().steps_total(), 15u);

  // online: from the start pose the robot performs the sequence on its own.
  ResetWorld();
  FreshFrames(dash);
  SetMode("online");
  for (int action : kSequence) {
    auto chosen = dash.Next([](const v1::Event& e) { return e.has_action(); });
    ASSERT_TRUE(chosen);
    EXPECT_EQ(chosen->action().source(), v1::ACTION_SOURCE_POLICY);
    EXPECT_EQ(chosen->action().action().id(), action) << chosen->DebugString();
  }
  auto end = dash.Next([](const v1::Event& e) { return e.has_episode_end(); });
  ASSERT_TRUE(end);
  EXPECT_EQ(end->episode_end().outcome(), v1::OUTCOME_SUCCESS);
  auto truth_ctx = std::make_unique<grpc::ClientContext>();
  v1::GroundTruth truth;
  ASSERT_TRUE(world_->GetGroundTruth(truth_ctx.get(), {}, &truth).ok());
  EXPECT_EQ(truth.posture(), "sitting");

  // The bridge dies while the robot keeps acting online (mid-episode).
  ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_action(); }));
  bridge_->Signal(SIGKILL);
  EXPECT_EQ(bridge_->Wait(), -SIGKILL);
  ASSERT_TRUE(
      dash.Next([](const v1::Event& e) { return e.has_link() && !e.link().linked(); }));
  const uint64_t steps_before = Status().steps_total();
  StartBridge();
  // The first state after the gap is no transition: nothing learnt across it
  // (every transition learnt is a state event, so none came in between).
  auto first = dash.Next([](const v1::Event& e) { return e.has_state(); });
  ASSERT_TRUE(first);
  EXPECT_FALSE(first->state().transition()) << first->DebugString();
  // And the daemon resumes: the policy acts and learns again.
  ASSERT_TRUE(dash.Next([](const v1::Event& e) {
    return e.has_action() && e.action().source() == v1::ACTION_SOURCE_POLICY;
  }));
  ASSERT_TRUE(dash.Next(
      [](const v1::Event& e) { return e.has_state() && e.state().transition(); }));
  EXPECT_GT(Status().steps_total(), steps_before);
  SetMode("idle");
}

}  // namespace
}  // namespace aibo::testing
