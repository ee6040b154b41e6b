// The ambiguity report against the real aibod: a rule the bins cannot see
// ("sit when the ball is nearer than 400 mm" over one Distance bin of 300-499),
// praised at 350 mm and scolded at 450 mm, lands on one learnt state; the
// Events stream says so as it happens, Policy.ListAmbiguities names the state,
// both histories and Distance with an edge between the two, and so does
// `aiboctl why --ambiguous` run as a process.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/integration/daemon_harness.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using ::testing::HasSubstr;

// A person teaching over the remote control, with a dashboard and the robot
// linked; `ready` says whether it got there.
struct Lesson {
  explicit Lesson(const Daemon& daemon)
      : control(v1::Control::NewStub(daemon.channel())),
        policy(v1::Policy::NewStub(daemon.channel())),
        dash(daemon.channel(), /*skip_frames=*/true),
        robot(daemon.channel()),
        teleop(daemon.channel()) {
    ready =
        dash.Next([](const v1::Event& e) { return e.has_link() && e.link().linked(); })
            .has_value() &&
        SetModeOn(control.get(), "teach").ok() &&
        teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); });
  }

  // See TeachSitDownAndJudge.
  void Episode(int first, int distance, bool praise, uint64_t seq) {
    TeachSitDownAndJudge(
        robot, teleop,
        [this] {
          // The episode's first frame: the only one no action led to.
          return dash
              .Next([](const v1::Event& e) {
                return e.has_state() && !e.state().transition();
              })
              .has_value();
        },
        first, distance, praise, seq);
  }

  v1::ListAmbiguitiesReply Ambiguities() {
    grpc::ClientContext ctx;
    v1::ListAmbiguitiesReply reply;
    grpc::Status s = policy->ListAmbiguities(&ctx, {}, &reply);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return reply;
  }

  std::unique_ptr<v1::Control::Stub> control;
  std::unique_ptr<v1::Policy::Stub> policy;
  FakeDashboard dash;
  FakeRobot robot;
  FakeTeleop teleop;
  bool ready = false;
};

DaemonOptions WideEndingWindow() {
  DaemonOptions o;
  // A window no loaded machine can overrun.
  o.root_toml = "ending_feedback_ms = 600000";
  return o;
}

std::vector<std::string> Names(const v1::JudgedHistory& h) {
  std::vector<std::string> out;
  for (const v1::Action& a : h.actions()) out.push_back(a.name());
  return out;
}

// `aiboctl --addr ADDR args...` as a process: its stdout and exit code.
int Aiboctl(const Daemon& daemon, std::vector<std::string> args, std::string* out) {
  ChildOptions o;
  o.args = {"--addr", daemon.address()};
  o.args.insert(o.args.end(), args.begin(), args.end());
  o.stdout_to = ChildOptions::Stdout::kPipe;
  StatusOr<std::unique_ptr<ChildProcess>> child = ChildProcess::Start(AIBOCTL_BIN, o);
  if (!child.ok()) {
    *out = child.status().ToString();
    return -1;
  }
  for (;;) {
    StatusOr<std::string> line = (*child)->ReadLine(std::chrono::seconds(30));
    if (!line.ok()) break;
    *out += *line + "\n";
  }
  return (*child)->Wait();
}

TEST(AmbiguityIntegrationTest, PraiseAndScoldingInOneBinAreReportedWithTheEdge) {
  Daemon daemon(WideEndingWindow());
  ASSERT_TRUE(daemon.ok());
  Lesson lesson(daemon);
  ASSERT_TRUE(lesson.ready);

  EXPECT_EQ(lesson.Ambiguities().ambiguities_size(), 0);
  lesson.Episode(kWalkForward, 350, /*praise=*/true, 10);
  lesson.Episode(kTurnLeft, 450, /*praise=*/false, 20);

  // The scolding made the entry two-sided, and the dashboard heard it.
  auto found = lesson.dash.Next([](const v1::Event& e) { return e.has_ambiguity(); });
  ASSERT_TRUE(found);
  EXPECT_EQ(found->ambiguity().cause(), "scold");
  EXPECT_EQ(found->ambiguity().entry().positive(), 1u);
  EXPECT_EQ(found->ambiguity().entry().negative(), 1u);
  EXPECT_THAT(found->ambiguity().message(), HasSubstr("aiboctl why --ambiguous"));

  v1::ListAmbiguitiesReply reply = lesson.Ambiguities();
  EXPECT_EQ(reply.judgements(), 2u);
  ASSERT_EQ(reply.ambiguities_size(), 1) << reply.DebugString();
  const v1::Ambiguity& a = reply.ambiguities(0);
  EXPECT_EQ(a.entry().id(), found->ambiguity().entry().id());
  EXPECT_EQ(a.entry().state(), found->ambiguity().entry().state());
  // Pink_Ball 1, Distance bin 1 (300-499), sit_down remembered.
  EXPECT_THAT(std::vector<int>(a.bins().begin(), a.bins().end()),
              ::testing::ElementsAre(1, 1));
  ASSERT_EQ(a.memory_size(), 1);
  EXPECT_EQ(a.memory(0).name(), "sit_down");
  EXPECT_EQ(a.praised(), 1u);
  EXPECT_EQ(a.scolded(), 1u);
  EXPECT_THAT(Names(a.praised_history()),
              ::testing::ElementsAre("walk_forward", "sit_down"));
  EXPECT_THAT(Names(a.scolded_history()),
              ::testing::ElementsAre("turn_left", "sit_down"));
  EXPECT_EQ(a.best_sensor(), "Distance");
  EXPECT_FALSE(a.best_previous_frame());
  EXPECT_GT(a.suggested_edge(), 350);
  EXPECT_LT(a.suggested_edge(), 450);
  ASSERT_GE(a.sensors_size(), 2);
  EXPECT_EQ(a.sensors(0).sensor(), "Pink_Ball");
  EXPECT_EQ(a.sensors(0).order(), v1::SensorSeparation::ORDER_NONE);
  EXPECT_EQ(a.sensors(1).order(), v1::SensorSeparation::ORDER_PRAISED_BELOW);
  EXPECT_THAT(a.explanation(), HasSubstr("a bin edge at 400"));

  std::string out;
  ASSERT_EQ(Aiboctl(daemon, {"why", "--ambiguous"}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("ambiguous: reward entry"));
  EXPECT_THAT(out, HasSubstr("Pink_Ball bin 1, Distance bin 1; memory sit_down"));
  EXPECT_THAT(out, HasSubstr("praised 1x after: walk_forward, sit_down"));
  EXPECT_THAT(out, HasSubstr("scolded 1x after: turn_left, sit_down"));
  EXPECT_THAT(out, HasSubstr("Distance differed: a bin edge at 400"));

  out.clear();
  ASSERT_EQ(Aiboctl(daemon, {"-o", "json", "why", "--ambiguous"}, &out), 0) << out;
  EXPECT_THAT(
      out,
      HasSubstr(R"("best":{"edge":400.0,"previous_frame":false,"sensor":"Distance"})"));
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(AmbiguityIntegrationTest, JudgementsThatAgreeAreNoAmbiguity) {
  Daemon daemon(WideEndingWindow());
  ASSERT_TRUE(daemon.ok());
  Lesson lesson(daemon);
  ASSERT_TRUE(lesson.ready);
  lesson.Episode(kWalkForward, 350, /*praise=*/true, 10);
  lesson.Episode(kTurnLeft, 800, /*praise=*/false, 20);    // another bin
  lesson.Episode(kWalkForward, 340, /*praise=*/true, 30);  // the first again

  v1::ListAmbiguitiesReply reply = lesson.Ambiguities();
  EXPECT_EQ(reply.judgements(), 3u);
  EXPECT_EQ(reply.ambiguities_size(), 0) << reply.DebugString();
  std::string out;
  ASSERT_EQ(Aiboctl(daemon, {"why", "--ambiguous"}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("no ambiguous states"));
  EXPECT_EQ(daemon.Stop(), 0);
}

}  // namespace
}  // namespace aibo::testing
