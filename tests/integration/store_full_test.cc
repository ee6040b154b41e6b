// A store that cannot commit, from the binary: with store_max_pages set low,
// teaching goes on until an event is refused; the person's reply carries the
// store's RESOURCE_EXHAUSTED naming the file, Status.store_health shows it, the
// daemon keeps serving with its learner back at what the log holds, and a
// restart without the cap recovers every acknowledged event.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <string>

#include "tests/integration/daemon_harness.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using ::testing::HasSubstr;


v1::StatusReply GetStatus(const std::shared_ptr<grpc::Channel>& channel) {
  return StatusOf(v1::Control::NewStub(channel).get());
}

std::string RewardEntries(const std::shared_ptr<grpc::Channel>& channel) {
  auto stub = v1::Policy::NewStub(channel);
  grpc::ClientContext ctx;
  v1::ListRewardEntriesReply reply;
  grpc::Status s = stub->ListRewardEntries(&ctx, {}, &reply);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return reply.DebugString();
}

// What the learner knew after the last acknowledged event.
struct Acknowledged {
  uint64_t fingerprint = 0;
  std::string reward_entries;
  int events = 0;
};

TEST(DaemonStoreFullTest, ARefusedCommitIsReportedAndNothingAcknowledgedIsLost) {
  TempDir dir("aibod-full");
  const std::string state = dir.Path("state");
  Acknowledged acked;
  v1::TeleopUpdate refused;
  {
    DaemonOptions o;
    o.state_dir = state;
    // The cap never goes below the file's size: "as full as it is now".
    o.extra_args = {"--store-max-pages", "1"};
    Daemon daemon(o);
    ASSERT_TRUE(daemon.ok());
    auto control = v1::Control::NewStub(daemon.channel());
    FakeDashboard dash(daemon.channel(), /*skip_frames=*/true);
    FakeRobot robot(daemon.channel());
    ASSERT_TRUE(
        dash.Next([](const v1::Event& e) { return e.has_link() && e.link().linked(); }));
    ASSERT_TRUE(SetModeOn(control.get(), "teach").ok());
    FakeTeleop teleop(daemon.channel());
    ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
    acked.fingerprint = GetStatus(daemon.channel()).fingerprint();
    acked.reward_entries = RewardEntries(daemon.channel());

    // Each answer is either the acknowledgement or a rejection; everything
    // before a rejection was acknowledged and nothing is in flight when the
    // learner is read.
    auto answer = [&](const std::function<bool(const v1::TeleopUpdate&)>& ack) {
      return teleop.Next([&](const v1::TeleopUpdate& u) { return ack(u) || u.has_rejected(); });
    };
    auto remember = [&] {
      acked.fingerprint = GetStatus(daemon.channel()).fingerprint();
      acked.reward_entries = RewardEntries(daemon.channel());
      ++acked.events;
    };
    // Remembers an acknowledged answer; a rejection means the store is full:
    // it is kept and the answer is false.
    bool full = false;
    auto acknowledged = [&](const v1::TeleopUpdate& u) {
      if (u.has_rejected()) {
        refused = u;
        full = true;
        return false;
      }
      remember();
      return true;
    };
    uint64_t seq = 100, frame = 1;
    for (int round = 0; round < 1500 && !full; ++round) {
      // An episode: a frame, a command, the frame after it, praise.
      robot.Frame(round % 2, 200 + (round * 53) % 600, frame++);
      // The frame arrives on another stream: command once it is observed.
      ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_state(); }));
      teleop.Command(round % 3 == 0 ? kSitDown : kSearchPinkBall, ++seq);
      auto taken = answer([](const v1::TeleopUpdate& u) { return u.has_action(); });
      ASSERT_TRUE(taken) << "no answer to command " << seq << " (round " << round << ")";
      if (!acknowledged(*taken)) break;
      auto cmd = robot.NextAction();
      ASSERT_TRUE(cmd);
      robot.Finished(cmd->action().command_id());
      robot.Frame((round + 1) % 2, 250 + (round * 31) % 600, frame++);
      ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_state(); }));
      auto step = answer([](const v1::TeleopUpdate& u) { return u.has_step(); });
      ASSERT_TRUE(step) << "no step after command " << seq;
      if (!acknowledged(*step)) break;
      if (step->step().episode_ended()) continue;  // a taught final state
      teleop.Praise(++seq);
      auto feedback = answer([](const v1::TeleopUpdate& u) { return u.has_feedback(); });
      ASSERT_TRUE(feedback) << "no answer to praise " << seq;
      if (!acknowledged(*feedback)) break;
    }
    ASSERT_TRUE(full) << "the capped store never filled";
    EXPECT_GT(acked.events, 0);

    // The reply carries the store's error, naming the file.
    EXPECT_EQ(refused.rejected().code(),
              static_cast<int>(grpc::StatusCode::RESOURCE_EXHAUSTED))
        << refused.DebugString();
    EXPECT_THAT(refused.rejected().message(), HasSubstr("aibod.db"));
    EXPECT_THAT(refused.rejected().message(), HasSubstr("full"));
    // Status shows it; the daemon keeps answering.
    v1::StatusReply st = GetStatus(daemon.channel());
    EXPECT_THAT(st.store_health(), HasSubstr("RESOURCE_EXHAUSTED"));
    EXPECT_THAT(st.store_health(), HasSubstr("aibod.db"));
    EXPECT_EQ(CheckHealth(daemon.channel()), Health::kServing);

    // While the store is full, what is refused is not learnt: praise (which
    // adds a reward entry and ends the episode) until one is refused for the
    // store; those that still fit are acknowledged like any other.
    // First the robot's action (sent even when its record was refused) stops.
    {
      const uint64_t stop = ++seq;
      teleop.Stop(stop);
      ASSERT_TRUE(teleop.Next([stop](const v1::TeleopUpdate& u) {
        return u.seq() == stop && (u.has_stopped() || u.has_rejected());
      }));
    }
    bool praise_refused = false;
    for (int round = 0; round < 200 && !praise_refused; ++round) {
      robot.Frame(round % 2, 300 + (round * 71) % 500, frame++);
      // Observed, or refused while the store is left alone after a failure.
      ASSERT_TRUE(
          dash.Next([](const v1::Event& e) { return e.has_state() || e.has_fault(); }));
      const uint64_t praise = ++seq;
      teleop.Praise(praise);
      // A refused frame answers with seq 0; wait for the praise's own answer.
      auto feedback = teleop.Next([praise](const v1::TeleopUpdate& u) {
        return u.seq() == praise && (u.has_feedback() || u.has_rejected());
      });
      ASSERT_TRUE(feedback) << "no answer to praise " << praise;
      if (feedback->has_feedback()) {
        remember();
      } else if (feedback->rejected().code() ==
                 static_cast<int>(grpc::StatusCode::RESOURCE_EXHAUSTED)) {
        praise_refused = true;
      }
      // Otherwise the frame before it was refused: no state to praise.
    }
    ASSERT_TRUE(praise_refused);
    EXPECT_THAT(GetStatus(daemon.channel()).store_health(), HasSubstr("aibod.db"));

    // The next change finds the learner rebuilt from the log: the refused
    // praise is not in it (a parameter change reaches the store whatever the
    // robot is doing; its own commit may be refused too).
    {
      grpc::ClientContext ctx;
      v1::SetParamsRequest req;
      req.mutable_params()->set_beta(8.5);
      v1::LearnerParams reply;
      grpc::Status s = control->SetParams(&ctx, req, &reply);
      EXPECT_TRUE(s.ok() || s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED)
          << s.error_message();
    }
    EXPECT_EQ(GetStatus(daemon.channel()).fingerprint(), acked.fingerprint);
    EXPECT_EQ(RewardEntries(daemon.channel()), acked.reward_entries);
    EXPECT_EQ(daemon.Stop(), 0);
  }

  // Restarted without the cap on the same store: every acknowledged event is
  // there, and the store works again.
  {
    DaemonOptions o;
    o.state_dir = state;
    Daemon daemon(o);
    ASSERT_TRUE(daemon.ok());
    v1::StatusReply st = GetStatus(daemon.channel());
    EXPECT_EQ(st.store_health(), "ok");
    EXPECT_EQ(st.fingerprint(), acked.fingerprint);
    EXPECT_EQ(RewardEntries(daemon.channel()), acked.reward_entries);
    EXPECT_EQ(daemon.Stop(), 0);
  }
}

TEST(DaemonStoreFullTest, ANegativeCapIsRefused) {
  TempDir dir("aibod-full");
  const std::string config = dir.Path("aibod.toml");
  std::ofstream(config) << "store_max_pages = -5\n";
  EXPECT_EQ(Daemon::RunToExit({"--config", config, "--print-config"}), 2);
  EXPECT_NE(Daemon::RunToExit({"--store-max-pages", "-5", "--print-config"}), 0);
}

}  // namespace
}  // namespace aibo::testing
