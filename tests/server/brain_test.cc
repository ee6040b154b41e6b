#include "server/brain.h"

#include <gtest/gtest.h>

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <memory>
#include <string>
#include <variant>

#include "aibo/v1/events.pb.h"
#include "learning/clock.h"
#include "learning/thesis_settings.h"
#include "server/brain_types.h"
#include "server/event_hub.h"
#include "server/metrics.h"
#include "tests/fakes/fake_channels.h"

namespace aibo::server {
namespace {

using std::chrono::milliseconds;
using Act = RobotCommand::Act;

// The alternative T of `v` (a command's or an update's kind); fails the test
// when `v` holds another.
template <typename T, typename V>
const T& Kind(const V& v) {
  EXPECT_TRUE(std::holds_alternative<T>(v.kind));
  static const T kNone{};
  const T* k = std::get_if<T>(&v.kind);
  return k != nullptr ? *k : kNone;
}

// A brain over the unrecorded driver and a manual clock, run by the test's own
// io_context: the test calls the brain directly (it is the strand's only
// thread) and Poll() runs what the brain posted (commit acknowledgements).
class ServerBrainTest : public ::testing::Test {
 protected:
  void Make(Mode initial, milliseconds lease = milliseconds(500),
            milliseconds action = milliseconds(5000)) {
    BrainOptions o;
    o.learner = learning::BehaviourSequenceConfig();
    o.clock = &clock_;
    o.lease_timeout = lease;
    o.action_timeout = action;
    o.praise_voice_ids = {7};
    o.initial_mode = initial;
    o.events = &hub_;
    o.metrics = &metrics_;
    StatusOr<std::unique_ptr<Brain>> made = Brain::Create(io_, std::move(o));
    ASSERT_TRUE(made.ok()) << made.status().ToString();
    brain_ = std::move(*made);
    events_ = hub_.Subscribe(false, nullptr);
  }
  void Poll() {
    io_.restart();
    io_.poll();
  }
  void RunFor(milliseconds d) {
    io_.restart();
    io_.run_for(d);
  }
  void Frame(int pink_ball, uint64_t seq) {
    SensorFrame frame;
    frame.seq = seq;
    frame.values.push_back(SensorReading{"Pink_Ball", int64_t{pink_ball}});
    brain_->OnBridgeMessage(&robot_, BridgeEvent{frame});
    Poll();
  }
  void Finished(uint64_t command_id) {
    brain_->OnBridgeMessage(&robot_,
                            BridgeEvent{BridgeEvent::Finished{command_id, true, ""}});
    Poll();
  }
  void Teleop(const TeleopCommand& r) {
    brain_->OnTeleopRequest(&teleop_, r);
    Poll();
  }
  // The teleop client's Rejected answer to request `seq`; null when none came.
  const TeleopUpdate::Rejected* RejectionOf(uint64_t seq) const {
    for (const TeleopUpdate& u : teleop_.sent) {
      const auto* r = std::get_if<TeleopUpdate::Rejected>(&u.kind);
      if (u.seq == seq && r != nullptr) return r;
    }
    return nullptr;
  }
  // The faults published so far, by `what`.
  std::vector<aibo::v1::Fault> Faults() {
    std::vector<aibo::v1::Fault> out;
    aibo::v1::Event e;
    while (events_->Pop(&e)) {
      if (e.has_fault()) out.push_back(e.fault());
    }
    return out;
  }

  boost::asio::io_context io_;
  learning::ManualClock clock_{1'000'000};
  EventHub hub_{1000};
  Metrics metrics_;
  std::shared_ptr<EventHub::Subscriber> events_;
  FakeRobotChannel robot_;
  FakeTeleopChannel teleop_;
  std::unique_ptr<Brain> brain_;
};

TEST_F(ServerBrainTest, FramesLeadToActionsAndAFinishedActionToAStep) {
  Make(Mode::kIdle);
  ASSERT_TRUE(brain_->AttachRobot(&robot_).ok());
  ASSERT_TRUE(brain_->SetMode("online").ok());
  Frame(0, 1);
  ASSERT_EQ(robot_.sent.size(), 1u);
  EXPECT_EQ(Kind<Act>(robot_.sent[0]).command_id, 1u);
  EXPECT_EQ(Kind<Act>(robot_.sent[0]).timeout_ms, 5000u);
  EXPECT_EQ(metrics_.actions_policy.load(), 1u);

  // A frame mid-action is tracked, not acted on.
  Frame(0, 2);
  EXPECT_EQ(robot_.sent.size(), 1u);

  Finished(1);
  Frame(1, 3);
  ASSERT_EQ(robot_.sent.size(), 2u);
  EXPECT_EQ(Kind<Act>(robot_.sent[1]).command_id, 2u);
  EXPECT_EQ(metrics_.steps.load(), 1u);
  EXPECT_EQ(brain_->learner().step(), 1u);
}

TEST_F(ServerBrainTest, ABadFrameIsRejectedToTheRobotNamingTheSensor) {
  Make(Mode::kIdle);
  ASSERT_TRUE(brain_->AttachRobot(&robot_).ok());
  SensorFrame empty;
  empty.seq = 9;
  brain_->OnBridgeMessage(&robot_, BridgeEvent{empty});
  ASSERT_EQ(robot_.sent.size(), 1u);
  const auto& rejection = Kind<RobotCommand::Rejection>(robot_.sent[0]);
  EXPECT_EQ(rejection.code, StatusCode::kInvalidArgument);
  EXPECT_EQ(rejection.message, "frame.values: sensor 'Pink_Ball' is missing");
  EXPECT_EQ(rejection.frame_seq, 9u);
  EXPECT_EQ(metrics_.rejected_frames.load(), 1u);
}

TEST_F(ServerBrainTest, APersonsCommandInTeachModeIsSentAndAnsweredOnceCommitted) {
  Make(Mode::kTeach);
  ASSERT_TRUE(brain_->AttachRobot(&robot_).ok());
  ASSERT_TRUE(brain_->AttachTeleop(&teleop_).ok());
  ASSERT_EQ(teleop_.sent.size(), 1u);
  EXPECT_EQ(Kind<TeleopUpdate::Accepted>(teleop_.sent[0]).lease_timeout_ms, 500u);

  Frame(0, 1);
  EXPECT_TRUE(robot_.sent.empty()) << "in teach mode the policy does not act";

  Teleop(TeleopCommand{7, TeleopCommand::Command{3}});
  ASSERT_EQ(robot_.sent.size(), 1u);
  EXPECT_EQ(Kind<Act>(robot_.sent[0]).action, learning::ActionId{3});
  ASSERT_EQ(teleop_.sent.size(), 2u);
  EXPECT_EQ(teleop_.sent[1].seq, 7u);
  const auto& taken = Kind<TeleopUpdate::ActionTaken>(teleop_.sent[1]);
  EXPECT_EQ(taken.action, learning::ActionId{3});
  EXPECT_EQ(taken.source, learning::ActionSource::kPerson);
  EXPECT_EQ(taken.command_id, 1u);
  EXPECT_EQ(metrics_.actions_person.load(), 1u);

  // While it runs, the next command is queued and goes once it finished.
  Teleop(TeleopCommand{8, TeleopCommand::Command{4}});
  ASSERT_EQ(teleop_.sent.size(), 3u);
  EXPECT_EQ(teleop_.sent[2].seq, 8u);
  EXPECT_EQ(Kind<TeleopUpdate::Queued>(teleop_.sent[2]).action, learning::ActionId{4});
  Finished(1);
  Frame(0, 2);
  ASSERT_EQ(robot_.sent.size(), 2u);
  EXPECT_EQ(Kind<Act>(robot_.sent[1]).action, learning::ActionId{4});
}

// Praise ends the episode, and the next one has no state until its first
// frame: a key pressed in between waits for that frame instead of being
// refused.
TEST_F(ServerBrainTest, ACommandBeforeTheEpisodesFirstFrameIsQueuedAndRunsWhenItComes) {
  Make(Mode::kTeach);
  ASSERT_TRUE(brain_->AttachRobot(&robot_).ok());
  ASSERT_TRUE(brain_->AttachTeleop(&teleop_).ok());
  Frame(0, 1);
  Teleop(TeleopCommand{7, TeleopCommand::Command{3}});
  ASSERT_EQ(robot_.sent.size(), 1u);
  Finished(1);
  Frame(1, 2);
  Teleop(TeleopCommand{8, TeleopCommand::Praise{}});
  ASSERT_TRUE(std::holds_alternative<TeleopUpdate::Feedback>(teleop_.sent.back().kind));
  ASSERT_FALSE(brain_->learner().has_state());

  Teleop(TeleopCommand{9, TeleopCommand::Command{4}});
  EXPECT_EQ(teleop_.sent.back().seq, 9u);
  EXPECT_EQ(Kind<TeleopUpdate::Queued>(teleop_.sent.back()).action,
            learning::ActionId{4});
  EXPECT_EQ(robot_.sent.size(), 1u) << "nothing is sent before the episode's first frame";

  Frame(0, 3);
  ASSERT_EQ(robot_.sent.size(), 2u);
  EXPECT_EQ(Kind<Act>(robot_.sent[1]).action, learning::ActionId{4});
  EXPECT_EQ(teleop_.sent.back().seq, 9u);
  const auto& taken = Kind<TeleopUpdate::ActionTaken>(teleop_.sent.back());
  EXPECT_EQ(taken.action, learning::ActionId{4});
  EXPECT_EQ(taken.source, learning::ActionSource::kPerson);
}

// The wait for a first frame is bounded by the lease: a robot that sends
// none gets the command dropped and its client told, not a command that
// runs whenever a frame comes.
TEST_F(ServerBrainTest,
       AQueuedCommandWithNoFrameWithinTheLeaseIsDroppedAndItsClientTold) {
  Make(Mode::kTeach, milliseconds(200));
  ASSERT_TRUE(brain_->AttachRobot(&robot_).ok());
  ASSERT_TRUE(brain_->AttachTeleop(&teleop_).ok());
  Teleop(TeleopCommand{5, TeleopCommand::Command{4}});
  EXPECT_EQ(Kind<TeleopUpdate::Queued>(teleop_.sent.back()).action,
            learning::ActionId{4});
  // Heartbeats keep the lease; the command's wait ends at 200 ms all the same.
  uint64_t seq = 6;
  for (int i = 0; i < 5; ++i) {
    RunFor(milliseconds(80));
    Teleop(TeleopCommand{seq++, TeleopCommand::Heartbeat{}});
  }
  ASSERT_FALSE(teleop_.closed.has_value()) << "the lease was kept";
  const TeleopUpdate::Rejected* rejected = RejectionOf(5);
  ASSERT_NE(rejected, nullptr) << "the client was not told";
  EXPECT_EQ(rejected->code, StatusCode::kDeadlineExceeded);
  EXPECT_EQ(rejected->message,
            "command: dropped before it ran: no sensor frame came within 200 ms (the "
            "lease) to start the episode");
  Frame(0, 1);
  EXPECT_TRUE(robot_.sent.empty()) << "a dropped command does not run later";
}

// A command queued behind a running action, then overtaken by praise or a
// mode without commands, is dropped with the reason, never left unanswered.
TEST_F(ServerBrainTest, AQueuedCommandThatCannotRunIsAnsweredWithTheReason) {
  Make(Mode::kTeach);
  ASSERT_TRUE(brain_->AttachRobot(&robot_).ok());
  ASSERT_TRUE(brain_->AttachTeleop(&teleop_).ok());
  Frame(0, 1);
  Teleop(TeleopCommand{7, TeleopCommand::Command{3}});
  Teleop(TeleopCommand{8, TeleopCommand::Command{4}});
  ASSERT_TRUE(std::holds_alternative<TeleopUpdate::Queued>(teleop_.sent.back().kind));
  Teleop(TeleopCommand{9, TeleopCommand::Praise{}});
  const TeleopUpdate::Rejected* by_praise = RejectionOf(8);
  ASSERT_NE(by_praise, nullptr) << "the client was not told";
  EXPECT_EQ(by_praise->message,
            "command: dropped before it ran: praise ended the episode");

  Frame(0, 2);
  Teleop(TeleopCommand{10, TeleopCommand::Command{3}});
  Teleop(TeleopCommand{11, TeleopCommand::Command{4}});
  ASSERT_TRUE(std::holds_alternative<TeleopUpdate::Queued>(teleop_.sent.back().kind));
  ASSERT_TRUE(brain_->SetMode("idle").ok());
  Poll();
  const TeleopUpdate::Rejected* by_mode = RejectionOf(11);
  ASSERT_NE(by_mode, nullptr) << "the client was not told";
  EXPECT_EQ(by_mode->message,
            "command: dropped before it ran: the mode changed to idle, which takes no "
            "commands");
}

TEST_F(ServerBrainTest, PraiseEndsTheEpisodeAndAnswersWithTheFeedback) {
  Make(Mode::kIdle);
  ASSERT_TRUE(brain_->AttachRobot(&robot_).ok());
  ASSERT_TRUE(brain_->SetMode("online").ok());
  ASSERT_TRUE(brain_->AttachTeleop(&teleop_).ok());
  Frame(0, 1);
  Finished(1);
  Frame(1, 2);
  const uint64_t episode = brain_->learner().episode();

  Teleop(TeleopCommand{5, TeleopCommand::Praise{}});
  ASSERT_FALSE(teleop_.sent.empty());
  EXPECT_EQ(teleop_.sent.back().seq, 5u);
  const auto& feedback = Kind<TeleopUpdate::Feedback>(teleop_.sent.back());
  EXPECT_EQ(feedback.episode, episode);
  EXPECT_EQ(feedback.verdict, learning::RewardKind::kPositiveFinal);
  EXPECT_NE(feedback.reward_entry, 0u);
  EXPECT_FALSE(feedback.ending);
  EXPECT_EQ(brain_->learner().episode(), episode + 1);
  EXPECT_EQ(metrics_.episodes_success.load(), 1u);
  EXPECT_EQ(metrics_.rewards_positive.load(), 1u);
  EXPECT_EQ(brain_->learner().reward_model().num_positive(), 1u);
}

TEST_F(ServerBrainTest, AVoiceIdConfiguredAsPraiseIsPraise) {
  Make(Mode::kIdle);
  ASSERT_TRUE(brain_->AttachRobot(&robot_).ok());
  ASSERT_TRUE(brain_->SetMode("online").ok());
  Frame(0, 1);
  const uint64_t episode = brain_->learner().episode();
  // Not configured: nothing happens.
  brain_->OnBridgeMessage(&robot_, BridgeEvent{BridgeEvent::Voice{8}});
  EXPECT_EQ(brain_->learner().episode(), episode);
  brain_->OnBridgeMessage(&robot_, BridgeEvent{BridgeEvent::Voice{7}});
  Poll();
  EXPECT_EQ(brain_->learner().episode(), episode + 1);
  EXPECT_EQ(metrics_.episodes_success.load(), 1u);
}

TEST_F(ServerBrainTest, AnActionNotFinishedInTimeIsAFaultAndStopsTheRobot) {
  Make(Mode::kIdle, milliseconds(10'000), milliseconds(20));
  ASSERT_TRUE(brain_->AttachRobot(&robot_).ok());
  ASSERT_TRUE(brain_->SetMode("online").ok());
  (void)Faults();
  Frame(0, 1);
  ASSERT_EQ(robot_.sent.size(), 1u);
  RunFor(milliseconds(300));
  ASSERT_GE(robot_.sent.size(), 2u);
  EXPECT_EQ(Kind<RobotCommand::Stop>(robot_.sent[1]).reason, "action timed out");
  EXPECT_EQ(metrics_.action_timeouts.load(), 1u);
  EXPECT_FALSE(brain_->learner().action_pending());
  std::vector<aibo::v1::Fault> faults = Faults();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].what(), "action_timeout");
  EXPECT_EQ(faults[0].message(), "the robot did not finish command 1 within 20 ms");
  EXPECT_EQ(faults[0].command_id(), 1u);

  // Its late finish is stale: the next frame starts a fresh action.
  Finished(1);
  Frame(0, 2);
  ASSERT_EQ(robot_.sent.size(), 3u);
  EXPECT_EQ(Kind<Act>(robot_.sent[2]).command_id, 2u);
}

TEST_F(ServerBrainTest, TheLeaseExpiresWithoutMessagesAndFreesTheControls) {
  Make(Mode::kTeach, milliseconds(20));
  ASSERT_TRUE(brain_->AttachTeleop(&teleop_).ok());
  FakeTeleopChannel second("second");
  Status refused = brain_->AttachTeleop(&second);
  EXPECT_EQ(refused.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(refused.message(), "teleop lease is held by fake-teleop");

  RunFor(milliseconds(300));
  ASSERT_TRUE(teleop_.closed.has_value());
  EXPECT_EQ(teleop_.closed->code(), StatusCode::kAborted);
  EXPECT_EQ(teleop_.closed->message(),
            "teleop lease expired after 20 ms without a message from fake-teleop");
  std::vector<aibo::v1::Fault> faults = Faults();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].what(), "lease_expired");
  EXPECT_TRUE(brain_->AttachTeleop(&second).ok());
}

TEST_F(ServerBrainTest, ModeChangesAreRefusedWithTheReason) {
  Make(Mode::kIdle);
  StatusOr<Mode> unknown = brain_->SetMode("bogus");
  EXPECT_EQ(unknown.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(
      unknown.status().message(),
      "mode: unknown mode 'bogus' (expected idle, teach, online, combined or offline)");

  StatusOr<Mode> no_robot = brain_->SetMode("online");
  EXPECT_EQ(no_robot.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(no_robot.status().message(),
            "mode: online needs a robot link and none is connected");
  EXPECT_EQ(brain_->mode(), Mode::kIdle);

  Status not_offline = brain_->StartDream(DreamRequest{}, nullptr);
  EXPECT_EQ(not_offline.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(
      not_offline.message(),
      "dreaming: aibod is in idle mode; dreams run in offline mode (aiboctl mode set "
      "offline)");

  ASSERT_TRUE(brain_->AttachRobot(&robot_).ok());
  StatusOr<Mode> previous = brain_->SetMode("online");
  ASSERT_TRUE(previous.ok()) << previous.status().ToString();
  EXPECT_EQ(*previous, Mode::kIdle);
  EXPECT_EQ(brain_->mode(), Mode::kOnline);

  // Online takes no commands from a person.
  ASSERT_TRUE(brain_->AttachTeleop(&teleop_).ok());
  Teleop(TeleopCommand{3, TeleopCommand::Command{1}});
  ASSERT_EQ(teleop_.sent.size(), 2u);
  EXPECT_EQ(teleop_.sent[1].seq, 3u);
  const auto& rejected = Kind<TeleopUpdate::Rejected>(teleop_.sent[1]);
  EXPECT_EQ(rejected.code, StatusCode::kFailedPrecondition);
  EXPECT_EQ(rejected.message,
            "command: mode online does not take commands (teach and combined do)");
}

}  // namespace
}  // namespace aibo::server
