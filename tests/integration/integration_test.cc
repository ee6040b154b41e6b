// End-to-end tests against the real aibod binary over loopback: the thesis's
// teach -> praise -> online -> combined override -> offline walk, the bad
// inputs the protocol must refuse, security, the lease and metrics.
#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <grpcpp/health_check_service_interface.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <fstream>
#include <string>

#include "tests/integration/daemon_harness.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using ::testing::HasSubstr;

constexpr int kUnknownAction = 99;

class Client {
 public:
  explicit Client(const std::shared_ptr<grpc::Channel>& channel, std::string token = "")
      : control(v1::Control::NewStub(channel)),
        policy(v1::Policy::NewStub(channel)),
        token_(std::move(token)) {}

  grpc::Status SetMode(const std::string& mode, v1::ModeReply* reply = nullptr) {
    return SetModeOn(control.get(), mode, token_, reply);
  }
  v1::StatusReply Status() { return StatusOf(control.get(), token_); }
  grpc::Status StatusCall(v1::StatusReply* reply) {
    grpc::ClientContext ctx;
    SetToken(&ctx, token_);
    return control->GetStatus(&ctx, {}, reply);
  }
  // Runs a dream and returns every progress message (the last has done set);
  // *status gets the call's status.
  std::vector<v1::DreamProgress> Dream(const v1::StartDreamingRequest& request,
                                       grpc::Status* status = nullptr) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
    auto reader = control->StartDreaming(&ctx, request);
    std::vector<v1::DreamProgress> out;
    v1::DreamProgress p;
    while (reader->Read(&p)) out.push_back(p);
    grpc::Status s = reader->Finish();
    if (status != nullptr) *status = s;
    return out;
  }
  grpc::Status SetParams(const v1::LearnerParams& p, v1::LearnerParams* out = nullptr) {
    grpc::ClientContext ctx;
    SetToken(&ctx, token_);
    v1::SetParamsRequest req;
    *req.mutable_params() = p;
    v1::LearnerParams local;
    return control->SetParams(&ctx, req, out ? out : &local);
  }
  grpc::Status Query(int pink_ball, int distance, std::vector<int> memory,
                     v1::PolicyAnswer* a) {
    grpc::ClientContext ctx;
    SetToken(&ctx, token_);
    v1::PolicyQuery q;
    auto* b = q.mutable_state()->add_sensors();
    b->set_name("Pink_Ball");
    b->set_raw(pink_ball);
    auto* d = q.mutable_state()->add_sensors();
    d->set_name("Distance");
    d->set_raw(distance);
    for (int m : memory) q.mutable_state()->add_memory(m);
    return policy->Query(&ctx, q, a);
  }

  std::unique_ptr<v1::Control::Stub> control;
  std::unique_ptr<v1::Policy::Stub> policy;

 private:
  std::string token_;
};

// The robot link attaches asynchronously; polls (bounded) until it has.
void WaitLinked(Client& client) {
  v1::StatusReply st;
  for (int i = 0; i < 2000 && !st.robot_linked(); ++i) {
    ASSERT_TRUE(client.StatusCall(&st).ok());
    if (!st.robot_linked()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(st.robot_linked());
}

// Polls (bounded) until the brain has seen a frame: the current state exists.
void WaitForState(Client& client) {
  grpc::Status s;
  for (int i = 0; i < 2000; ++i) {
    grpc::ClientContext ctx;
    v1::PolicyAnswer a;
    s = client.policy->Query(&ctx, v1::PolicyQuery(), &a);
    if (s.ok()) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  FAIL() << "no state: " << s.error_message();
}

DaemonOptions WithArgs(std::vector<std::string> args) {
  DaemonOptions o;
  o.extra_args = std::move(args);
  return o;
}
DaemonOptions WithStateDir(std::string dir) {
  DaemonOptions o;
  o.state_dir = std::move(dir);
  return o;
}

bool IsRejected(const v1::TeleopUpdate& u) { return u.has_rejected(); }

float QOf(const v1::PolicyAnswer& a, int action) {
  for (const auto& av : a.actions()) {
    if (av.action().id() == action) return av.q();
  }
  return -1e9f;
}

TEST(DaemonIntegrationTest, TeachPraiseOnlineCombinedOffline) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  Client client(daemon.channel());
  FakeDashboard dash(daemon.channel(), /*skip_frames=*/true);
  FakeRobot robot(daemon.channel());
  ASSERT_TRUE(
      dash.Next([](const v1::Event& e) { return e.has_link() && e.link().linked(); }));

  // teach: the robot does only what the person commands.
  ASSERT_TRUE(client.SetMode("teach").ok());
  FakeTeleop teleop(daemon.channel());
  ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
  robot.Frame(0, 800, 1);
  ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_state(); }));
  teleop.Command(kSearchPinkBall, 10);
  auto cmd = robot.NextAction();
  ASSERT_TRUE(cmd);
  EXPECT_EQ(cmd->action().action().id(), kSearchPinkBall);
  auto chosen = dash.Next([](const v1::Event& e) { return e.has_action(); });
  ASSERT_TRUE(chosen);
  EXPECT_EQ(chosen->action().source(), v1::ACTION_SOURCE_PERSON);
  robot.Finished(cmd->action().command_id());
  robot.Frame(1, 400, 2);
  auto step = teleop.Next([](const v1::TeleopUpdate& u) { return u.has_step(); });
  ASSERT_TRUE(step);
  EXPECT_EQ(step->step().reward_kind(), v1::REWARD_KIND_REMOTE_CONTROL);
  EXPECT_DOUBLE_EQ(step->step().reward(), 0.2);

  // praise makes the state a positive final state and ends the episode.
  teleop.Praise(11);
  auto feedback = teleop.Next([](const v1::TeleopUpdate& u) { return u.has_feedback(); });
  ASSERT_TRUE(feedback);
  EXPECT_EQ(feedback->feedback().verdict(), v1::REWARD_KIND_POSITIVE_FINAL);
  ASSERT_TRUE(dash.Next([](const v1::Event& e) {
    return e.has_episode_end() && e.episode_end().outcome() == v1::OUTCOME_SUCCESS;
  }));
  v1::StatusReply status = client.Status();
  EXPECT_EQ(status.mode(), "teach");
  EXPECT_EQ(status.remote_control_entries(), 1u);
  EXPECT_EQ(status.positive_final_entries(), 1u);
  EXPECT_EQ(status.steps_total(), 1u);
  EXPECT_GE(status.table_states(), 1u);

  // The taught action is now the greedy one where it was taught (instant learning).
  v1::PolicyAnswer answer;
  ASSERT_TRUE(client.Query(0, 800, {}, &answer).ok());
  EXPECT_EQ(answer.greedy().id(), kSearchPinkBall);
  EXPECT_GT(QOf(answer, kSearchPinkBall), QOf(answer, kDoNothing));
  EXPECT_FALSE(answer.explanation().empty());

  // online: the robot acts on its own policy; commands are refused, naming the mode.
  ASSERT_TRUE(client.SetMode("online").ok());
  ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_mode(); }));
  teleop.Command(kSitDown, 12);
  auto rejected = teleop.Next(IsRejected);
  ASSERT_TRUE(rejected);
  EXPECT_EQ(rejected->rejected().code(),
            static_cast<int>(grpc::StatusCode::FAILED_PRECONDITION));
  EXPECT_THAT(rejected->rejected().message(), HasSubstr("online"));
  robot.Frame(0, 800, 3);
  auto policy_cmd = robot.NextAction();
  ASSERT_TRUE(policy_cmd);
  auto policy_event = dash.Next([](const v1::Event& e) { return e.has_action(); });
  ASSERT_TRUE(policy_event);
  EXPECT_EQ(policy_event->action().source(), v1::ACTION_SOURCE_POLICY);
  EXPECT_EQ(policy_event->action().probabilities_size(), 5);

  // combined: a person's command overrides the policy's next choice.
  ASSERT_TRUE(client.SetMode("combined").ok());
  ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_mode(); }));
  teleop.Command(kSitDown, 13);
  // The command is queued behind the running policy action; the next command
  // the robot gets is the person's.
  auto queued = teleop.Next(
      [](const v1::TeleopUpdate& u) { return u.has_queued() || u.has_rejected(); });
  ASSERT_TRUE(queued);
  ASSERT_TRUE(queued->has_queued()) << queued->DebugString();
  EXPECT_EQ(queued->seq(), 13u);
  EXPECT_EQ(queued->queued().action().id(), kSitDown);
  robot.Finished(policy_cmd->action().command_id());
  robot.Frame(0, 600, 4);
  auto override_cmd = robot.NextAction();
  ASSERT_TRUE(override_cmd);
  EXPECT_EQ(override_cmd->action().action().id(), kSitDown);
  auto override_event = dash.Next([](const v1::Event& e) { return e.has_action(); });
  ASSERT_TRUE(override_event);
  EXPECT_EQ(override_event->action().source(), v1::ACTION_SOURCE_PERSON);
  robot.Finished(override_cmd->action().command_id());
  robot.Frame(0, 600, 5);
  ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) {
    return u.has_step() && u.step().action().id() == kSitDown;
  }));
  auto after_override = robot.NextAction();  // the policy acts again
  ASSERT_TRUE(after_override);

  // offline: the robot is stopped and holds still, and dreams.
  ASSERT_TRUE(client.SetMode("offline").ok());
  ASSERT_TRUE(robot.Next([](const v1::RobotCommand& c) { return c.has_stop(); }));
  ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_mode(); }));
  robot.Frame(1, 300, 6);
  ASSERT_TRUE(client.SetMode("idle").ok());
  // Between the frame and the mode change no action may have been chosen.
  auto next =
      dash.Next([](const v1::Event& e) { return e.has_action() || e.has_mode(); });
  ASSERT_TRUE(next);
  EXPECT_TRUE(next->has_mode()) << next->DebugString();
  {
    ASSERT_TRUE(client.SetMode("offline").ok());
    const uint64_t before = client.Status().fingerprint();
    std::vector<v1::DreamProgress> progress = client.Dream({});
    ASSERT_FALSE(progress.empty());
    const v1::DreamProgress& last = progress.back();
    EXPECT_TRUE(last.done());
    EXPECT_EQ(last.phase(), "installed") << last.DebugString();
    EXPECT_TRUE(last.installed());
    EXPECT_GE(last.episodes(), 1u);
    EXPECT_GT(last.updates(), 0u);
    EXPECT_NE(client.Status().fingerprint(), before);
    // Dashboards saw it end.
    auto dreamt = dash.Next(
        [](const v1::Event& e) { return e.has_dreaming() && e.dreaming().done(); });
    ASSERT_TRUE(dreamt);
    EXPECT_TRUE(dreamt->dreaming().installed());
  }
  teleop.Command(kSitDown, 14);
  rejected = teleop.Next(IsRejected);
  ASSERT_TRUE(rejected);
  EXPECT_THAT(rejected->rejected().message(), HasSubstr("offline"));

  EXPECT_EQ(daemon.Stop(), 0);
}

// A person at the remote control in teach mode, with a dashboard and the
// robot linked; `ready` says whether it got there.
struct Teaching {
  explicit Teaching(const Daemon& daemon)
      : client(daemon.channel()),
        dash(daemon.channel(), /*skip_frames=*/true),
        robot(daemon.channel()),
        ready(Teach()),
        teleop(daemon.channel()) {
    ready =
        ready && teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); });
  }
  bool Teach() {
    WaitLinked(client);
    return client.Status().robot_linked() && client.SetMode("teach").ok();
  }
  Client client;
  FakeDashboard dash;
  FakeRobot robot;
  bool ready;
  FakeTeleop teleop;
};

// Teach mode: sit from (no ball, 800 mm) to (ball, 400 mm), praised; then the
// same again, where the robot ends the episode itself; then the next episode's
// first frame.
void TeachAnEndingTheRobotThenReachesItself(FakeRobot& robot, FakeTeleop& teleop,
                                            FakeDashboard& dash) {
  for (uint64_t i = 0; i < 2; ++i) {
    robot.Frame(0, 800, 10 * i + 1);
    ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_state(); }));
    teleop.Command(kSitDown, 10 * i + 2);
    auto cmd = robot.NextAction();
    ASSERT_TRUE(cmd);
    robot.Finished(cmd->action().command_id());
    robot.Frame(1, 400, 10 * i + 3);
    auto step = teleop.Next([](const v1::TeleopUpdate& u) { return u.has_step(); });
    ASSERT_TRUE(step);
    if (i == 0) {
      EXPECT_FALSE(step->step().episode_ended());
      teleop.Praise(10 * i + 4);
      ASSERT_TRUE(
          teleop.Next([](const v1::TeleopUpdate& u) { return u.has_feedback(); }));
    } else {
      EXPECT_TRUE(step->step().episode_ended());
    }
    ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_episode_end(); }));
  }
  robot.Frame(0, 800, 30);
  ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_state(); }));
}

// One entry praised once and scolded once: of its 2 judgements 1 is the
// minority, so the consistency is 1 - (1 + 1) / (10 + 2); the harness's
// custom profile confirms nothing, so one judgement ends an episode.
void ExpectOneDisagreement(const v1::PersonConsistency& p) {
  EXPECT_EQ(p.repeated_judgements(), 2u);
  EXPECT_EQ(p.disagreements(), 1u);
  EXPECT_NEAR(p.consistency(), 1.0 - 2.0 / 12.0, 1e-12);
  EXPECT_LE(p.lead_to_end(), 1);
}

TEST(DaemonIntegrationTest,
     FeedbackRightAfterTheRobotEndedAnEpisodeItselfJudgesThatEnding) {
  TempDir state("aibod-test-state");
  uint64_t fingerprint = 0;
  // A window no loaded machine can overrun: the step rule is what is tested.
  DaemonOptions o = WithStateDir(state.path());
  o.root_toml = "ending_feedback_ms = 600000";
  {
    Daemon daemon(o);
    ASSERT_TRUE(daemon.ok());
    Teaching t(daemon);
    ASSERT_TRUE(t.ready);
    TeachAnEndingTheRobotThenReachesItself(t.robot, t.teleop, t.dash);
    Client& client = t.client;
    FakeDashboard& dash = t.dash;
    FakeRobot& robot = t.robot;
    FakeTeleop& teleop = t.teleop;
    const uint64_t running = client.Status().episode();

    // The person did not want that ending: the scolding judges it, and the
    // episode begun since goes on.
    teleop.Scold(40);
    auto judged = teleop.Next(
        [](const v1::TeleopUpdate& u) { return u.has_feedback() || u.has_rejected(); });
    ASSERT_TRUE(judged);
    ASSERT_TRUE(judged->has_feedback()) << judged->DebugString();
    EXPECT_TRUE(judged->feedback().ending());
    EXPECT_EQ(judged->feedback().episode(), running - 1);
    EXPECT_EQ(judged->feedback().verdict(), v1::REWARD_KIND_NEGATIVE_FINAL);
    auto reward = dash.Next([](const v1::Event& e) { return e.has_reward(); });
    ASSERT_TRUE(reward);
    EXPECT_THAT(reward->reward().cause(), HasSubstr("which the robot ended itself"));
    v1::StatusReply status = client.Status();
    EXPECT_EQ(status.episode(), running);
    EXPECT_EQ(status.positive_final_entries(), 0u);  // the same entry, now negative
    EXPECT_EQ(status.negative_final_entries(), 1u);
    // Praised once and scolded once: the person disagreed with themselves.
    ExpectOneDisagreement(status.person());

    // A second judgement of the same ending is refused, naming it.
    teleop.Praise(41);
    auto again = teleop.Next(IsRejected);
    ASSERT_TRUE(again);
    EXPECT_THAT(again->rejected().message(), HasSubstr("judged already"));

    // Once the running episode has made a step, feedback is about it.
    teleop.Command(kDoNothing, 42);
    auto cmd = robot.NextAction();
    ASSERT_TRUE(cmd);
    robot.Finished(cmd->action().command_id());
    robot.Frame(0, 700, 43);
    ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_step(); }));
    teleop.Praise(44);
    auto own = teleop.Next([](const v1::TeleopUpdate& u) { return u.has_feedback(); });
    ASSERT_TRUE(own);
    EXPECT_FALSE(own->feedback().ending());
    EXPECT_EQ(own->feedback().episode(), running);
    ASSERT_TRUE(dash.Next([](const v1::Event& e) {
      return e.has_episode_end() && e.episode_end().outcome() == v1::OUTCOME_SUCCESS;
    }));

    fingerprint = client.Status().fingerprint();
    EXPECT_EQ(daemon.Stop(), 0);
  }
  // The judgement is in the log: a restarted daemon has the same table.
  {
    Daemon daemon(o);
    ASSERT_TRUE(daemon.ok());
    Client client(daemon.channel());
    EXPECT_EQ(client.Status().fingerprint(), fingerprint);
    EXPECT_EQ(client.Status().negative_final_entries(), 1u);
    ExpectOneDisagreement(client.Status().person());
    EXPECT_EQ(daemon.Stop(), 0);
  }
}

TEST(DaemonIntegrationTest, WithoutTheEndingWindowFeedbackEndsTheRunningEpisode) {
  DaemonOptions o;
  o.root_toml = "ending_feedback_ms = 0";
  Daemon daemon(o);
  ASSERT_TRUE(daemon.ok());
  Teaching t(daemon);
  ASSERT_TRUE(t.ready);
  TeachAnEndingTheRobotThenReachesItself(t.robot, t.teleop, t.dash);
  Client& client = t.client;
  FakeTeleop& teleop = t.teleop;
  const uint64_t running = client.Status().episode();
  // As in the thesis: the scolding lands on the episode begun since, at its
  // first state, and ends it.
  teleop.Scold(40);
  auto fb = teleop.Next([](const v1::TeleopUpdate& u) { return u.has_feedback(); });
  ASSERT_TRUE(fb);
  EXPECT_FALSE(fb->feedback().ending());
  EXPECT_EQ(fb->feedback().episode(), running);
  v1::StatusReply status = client.Status();
  EXPECT_EQ(status.positive_final_entries(), 1u);
  EXPECT_EQ(status.negative_final_entries(), 1u);
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonIntegrationTest, BadInputIsRefusedAndTheDaemonKeepsRunning) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  Client client(daemon.channel());
  FakeRobot robot(daemon.channel());
  ASSERT_TRUE(client.SetMode("teach").ok());
  const uint64_t fingerprint = client.Status().fingerprint();

  // Frames: missing, non-numeric and NaN values, each naming the sensor.
  {
    v1::BridgeMessage m;
    m.mutable_frame()->set_seq(7);
    auto* b = m.mutable_frame()->add_values();
    b->set_name("Pink_Ball");
    b->set_raw(1);
    robot.Send(m);
    auto r = robot.Next([](const v1::RobotCommand& c) { return c.has_rejection(); });
    ASSERT_TRUE(r);
    EXPECT_EQ(r->rejection().code(),
              static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
    EXPECT_THAT(r->rejection().message(), HasSubstr("'Distance' is missing"));
    EXPECT_EQ(r->rejection().frame_seq(), 7u);

    m.mutable_frame()->add_values()->set_name("Distance");
    m.mutable_frame()->mutable_values(1)->set_unparsed("far");
    robot.Send(m);
    r = robot.Next([](const v1::RobotCommand& c) { return c.has_rejection(); });
    ASSERT_TRUE(r);
    EXPECT_THAT(r->rejection().message(), HasSubstr("'Distance' is not a number"));

    m.mutable_frame()->mutable_values(1)->set_real(std::nan(""));
    robot.Send(m);
    r = robot.Next([](const v1::RobotCommand& c) { return c.has_rejection(); });
    ASSERT_TRUE(r);
    EXPECT_THAT(r->rejection().message(), HasSubstr("'Distance' is NaN"));
  }

  // Teleop: an unknown action id.
  FakeTeleop teleop(daemon.channel());
  ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
  robot.Frame(0, 500);
  teleop.Command(kUnknownAction, 1);
  auto rejected = teleop.Next(IsRejected);
  ASSERT_TRUE(rejected);
  EXPECT_EQ(rejected->rejected().code(),
            static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
  EXPECT_THAT(rejected->rejected().message(), HasSubstr("command: unknown action id 99"));

  // A second teleop client and a second robot are refused, naming the holder.
  {
    FakeTeleop second(daemon.channel());
    grpc::Status s = second.WaitFinish();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_THAT(s.error_message(), HasSubstr("held by"));
  }
  {
    FakeRobot second(daemon.channel());
    grpc::Status s = second.Close();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_THAT(s.error_message(), HasSubstr("robot link is held by"));
  }

  // Parameters out of range name the field; nothing changes.
  struct Case {
    v1::LearnerParams params;
    std::string field;
  };
  std::vector<Case> cases(3);
  cases[0].params.set_alpha(1.5);
  cases[0].field = "alpha";
  cases[1].params.set_beta(-1);
  cases[1].field = "beta";
  cases[2].params.set_memory_length(11);
  cases[2].field = "memory_length";
  for (const Case& c : cases) {
    grpc::Status s = client.SetParams(c.params);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.field;
    EXPECT_THAT(s.error_message(), HasSubstr(c.field));
  }
  // Good values change live (and are logged: see LiveParamsSurviveRestarts); a
  // refused request changed nothing.
  v1::LearnerParams good;
  good.set_beta(20);
  good.set_alpha(0.5);
  v1::LearnerParams applied;
  ASSERT_TRUE(client.SetParams(good, &applied).ok());
  EXPECT_DOUBLE_EQ(applied.beta(), 20);
  EXPECT_DOUBLE_EQ(applied.alpha(), 0.5);
  EXPECT_EQ(applied.memory_length(), 1);
  v1::LearnerParams half;
  half.set_alpha(0.7);
  half.set_gamma(2);
  grpc::Status refused = client.SetParams(half);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(refused.error_message(), HasSubstr("gamma"));
  {
    grpc::ClientContext ctx;
    v1::LearnerParams now;
    ASSERT_TRUE(client.control->GetParams(&ctx, {}, &now).ok());
    EXPECT_DOUBLE_EQ(now.alpha(), 0.5);
    EXPECT_DOUBLE_EQ(now.gamma(), applied.gamma());
  }

  // An unknown mode name.
  grpc::Status s = client.SetMode("sleepy");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("mode"));

  // An oversized message.
  {
    grpc::ClientContext ctx;
    v1::PolicyQuery q;
    q.mutable_state()->add_sensors()->set_name(std::string(2 << 20, 'x'));
    v1::PolicyAnswer a;
    s = client.policy->Query(&ctx, q, &a);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  }
  // A query with a bad state names the sensor.
  {
    v1::PolicyAnswer a;
    grpc::ClientContext ctx;
    v1::PolicyQuery q;
    q.mutable_state()->add_sensors()->set_name("Pink_Ball");
    s = client.policy->Query(&ctx, q, &a);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(),
                HasSubstr("state.sensors: sensor 'Pink_Ball' has no value"));
  }
  // Deleting an entry that does not exist.
  {
    grpc::ClientContext ctx;
    v1::DeleteRewardEntryRequest req;
    req.set_id(12345);
    v1::DeleteRewardEntryReply reply;
    s = client.policy->DeleteRewardEntry(&ctx, req, &reply);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  }
  // Nothing learnt from all that.
  EXPECT_EQ(client.Status().fingerprint(), fingerprint);

  // Clients that disconnect mid-stream free their place for the next one.
  teleop.Cancel();
  robot.Cancel();
  // The daemon notices the cancellations on its own time; wait until it has.
  v1::StatusReply st;
  for (int i = 0; i < 1000; ++i) {
    ASSERT_TRUE(client.StatusCall(&st).ok());
    if (st.teleop_holder().empty() && !st.robot_linked()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(st.teleop_holder().empty());
  ASSERT_FALSE(st.robot_linked());
  {
    FakeTeleop again(daemon.channel());
    EXPECT_TRUE(again.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
  }
  {
    FakeRobot again(daemon.channel());
    again.Frame(1, 200);
    ASSERT_TRUE(client.StatusCall(&st).ok());
  }
  EXPECT_EQ(daemon.Stop(), 0);
}

// A key pressed right after praise, before the next episode's first frame,
// waits for that frame and runs there instead of being refused.
TEST(DaemonIntegrationTest, ACommandRightAfterPraiseRunsAtTheNextEpisodesFirstFrame) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  Client client(daemon.channel());
  FakeRobot robot(daemon.channel());
  ASSERT_TRUE(client.SetMode("teach").ok());
  robot.Frame(0, 800, 1);
  WaitForState(client);
  FakeTeleop teleop(daemon.channel());
  ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
  teleop.Praise(1);
  ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_feedback(); }));

  teleop.Command(kSitDown, 2);
  auto answer = teleop.Next([](const v1::TeleopUpdate& u) {
    return u.seq() == 2 && (u.has_queued() || u.has_rejected() || u.has_action());
  });
  ASSERT_TRUE(answer);
  EXPECT_TRUE(answer->has_queued()) << answer->DebugString();
  robot.Frame(1, 400, 2);
  auto cmd = robot.NextAction();
  ASSERT_TRUE(cmd);
  EXPECT_EQ(cmd->action().action().id(), kSitDown);
  auto taken = teleop.Next(
      [](const v1::TeleopUpdate& u) { return u.seq() == 2 && u.has_action(); });
  ASSERT_TRUE(taken);
  EXPECT_EQ(taken->action().source(), v1::ACTION_SOURCE_PERSON);
}

TEST(DaemonIntegrationTest, SilenceEndsTheLeaseAndStopsTheRobot) {
  Daemon daemon(WithArgs({"--lease-timeout-ms", "200"}));
  ASSERT_TRUE(daemon.ok());
  Client client(daemon.channel());
  FakeRobot robot(daemon.channel());
  ASSERT_TRUE(client.SetMode("teach").ok());
  robot.Frame(0, 500);
  WaitForState(client);
  FakeTeleop teleop(daemon.channel());
  ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
  teleop.Command(kSearchPinkBall, 1);
  ASSERT_TRUE(robot.NextAction());
  // No more messages: the lease runs out, the robot is told to stop.
  ASSERT_TRUE(robot.Next([](const v1::RobotCommand& c) { return c.has_stop(); }));
  grpc::Status s = teleop.WaitFinish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::ABORTED);
  EXPECT_THAT(s.error_message(), HasSubstr("lease expired"));
  EXPECT_TRUE(client.Status().teleop_holder().empty());
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonIntegrationTest, AnActionNotFinishedInTimeIsAFault) {
  Daemon daemon(WithArgs({"--action-timeout-ms", "200"}));
  ASSERT_TRUE(daemon.ok());
  Client client(daemon.channel());
  FakeDashboard dash(daemon.channel(), true);
  FakeRobot robot(daemon.channel());
  ASSERT_TRUE(dash.Next([](const v1::Event& e) { return e.has_link(); }));
  ASSERT_TRUE(client.SetMode("online").ok());
  robot.Frame(0, 500);
  auto cmd = robot.NextAction();
  ASSERT_TRUE(cmd);
  auto fault = dash.Next([](const v1::Event& e) { return e.has_fault(); });
  ASSERT_TRUE(fault);
  EXPECT_EQ(fault->fault().what(), "action_timeout");
  EXPECT_EQ(fault->fault().command_id(), cmd->action().command_id());
  ASSERT_TRUE(robot.Next([](const v1::RobotCommand& c) { return c.has_stop(); }));
  // The late notice is ignored; the next frame starts afresh, nothing learnt across.
  robot.Finished(cmd->action().command_id());
  robot.Frame(1, 500);
  ASSERT_TRUE(robot.NextAction());
  EXPECT_EQ(client.Status().steps_total(), 0u);
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonIntegrationTest, RobotLostPausesTheEpisode) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  Client client(daemon.channel());
  FakeRobot robot(daemon.channel());
  WaitLinked(client);
  ASSERT_TRUE(client.SetMode("online").ok());
  robot.Frame(0, 500);
  auto cmd = robot.NextAction();
  ASSERT_TRUE(cmd);
  v1::BridgeMessage lost;
  lost.mutable_lost()->set_reason("tcp reset");
  robot.Send(lost);
  v1::BridgeMessage back;
  back.mutable_back();
  robot.Send(back);
  robot.Finished(cmd->action().command_id());  // stale after the gap
  robot.Frame(1, 300);
  ASSERT_TRUE(robot.NextAction());
  EXPECT_EQ(client.Status().steps_total(), 0u);
  EXPECT_EQ(daemon.Stop(), 0);
}

// Teaches one episode, stops aibod (SIGTERM: snapshot), starts it again on the
// same state directory and asks the same questions.
TEST(DaemonIntegrationTest, ARestartedDaemonHasTheSameTable) {
  TempDir state("aibod-test-state");
  auto ask = [](Client& client, v1::StatusReply* status,
                std::vector<v1::PolicyAnswer>* answers) {
    *status = client.Status();
    answers->clear();
    for (int ball : {0, 1}) {
      for (int distance : {200, 800}) {
        v1::PolicyAnswer a;
        ASSERT_TRUE(client.Query(ball, distance, {kSearchPinkBall}, &a).ok());
        answers->push_back(a);
      }
    }
  };
  v1::StatusReply before, after;
  std::vector<v1::PolicyAnswer> answers_before, answers_after;
  {
    Daemon daemon(WithStateDir(state.path()));
    ASSERT_TRUE(daemon.ok());
    Client client(daemon.channel());
    FakeRobot robot(daemon.channel());
    ASSERT_TRUE(client.SetMode("teach").ok());
    FakeTeleop teleop(daemon.channel());
    ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
    robot.Frame(0, 800);
    WaitForState(client);
    uint64_t seq = 1;
    for (int action : {kSearchPinkBall, kSitDown}) {
      teleop.Command(action, seq++);
      auto cmd = robot.NextAction();
      ASSERT_TRUE(cmd);
      robot.Finished(cmd->action().command_id());
      robot.Frame(1, 200);
      ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_step(); }));
    }
    teleop.Praise(seq++);
    ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_feedback(); }));
    ask(client, &before, &answers_before);
    EXPECT_EQ(before.store_health(), "ok");
    EXPECT_EQ(before.positive_final_entries(), 1u);
    EXPECT_EQ(daemon.Stop(), 0);
  }
  {
    Daemon daemon(WithStateDir(state.path()));
    ASSERT_TRUE(daemon.ok());
    Client client(daemon.channel());
    ask(client, &after, &answers_after);
    EXPECT_EQ(daemon.Stop(), 0);
  }
  EXPECT_EQ(after.fingerprint(), before.fingerprint());
  EXPECT_EQ(after.table_states(), before.table_states());
  EXPECT_EQ(after.remote_control_entries(), before.remote_control_entries());
  EXPECT_EQ(after.positive_final_entries(), before.positive_final_entries());
  ASSERT_EQ(answers_after.size(), answers_before.size());
  for (size_t i = 0; i < answers_before.size(); ++i) {
    EXPECT_EQ(answers_after[i].SerializeAsString(), answers_before[i].SerializeAsString())
        << i;
  }
}

TEST(DaemonIntegrationTest, SighupAppliesTheLiveFieldsOfTheEditedConfig) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  Client client(daemon.channel());
  auto beta = [&] {
    grpc::ClientContext ctx;
    v1::LearnerParams p;
    EXPECT_TRUE(client.control->GetParams(&ctx, {}, &p).ok());
    return p.beta();
  };
  ASSERT_DOUBLE_EQ(beta(), 9);
  std::string text;
  {
    std::ifstream in(daemon.config_path());
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto at = text.find("beta = 9");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 8, "beta = 25");
  std::ofstream(daemon.config_path()) << text;
  daemon.Signal(SIGHUP);
  double now = 0;
  for (int i = 0; i < 1000 && now != 25; ++i) {
    now = beta();
    if (now != 25) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_DOUBLE_EQ(now, 25);
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonIntegrationTest, NonLoopbackWithoutTlsIsRefused) {
  EXPECT_EQ(Daemon::RunToExit({"--listen", "0.0.0.0:0", "--metrics-listen", "off"}), 2);
}

TEST(DaemonIntegrationTest, WorldReadableTokenFileIsRefused) {
  const std::string path = "/tmp/aibod-test-tokens-" + std::to_string(getpid());
  std::ofstream(path) << "operator op-token-0123456789abcdef\n";
  chmod(path.c_str(), 0644);
  EXPECT_EQ(Daemon::RunToExit({"--listen", "127.0.0.1:0", "--metrics-listen", "off",
                               "--token-file", path}),
            2);
  unlink(path.c_str());
}

TEST(DaemonIntegrationTest, TokensCarryRoles) {
  const std::string path = "/tmp/aibod-test-tokens-ok-" + std::to_string(getpid());
  std::ofstream(path) << "# role token\n"
                      << "viewer view-token-0123456789abcdef\n"
                      << "operator op-token-0123456789abcdef\n"
                      << "robot robot-token-0123456789abcdef\n";
  chmod(path.c_str(), 0600);
  Daemon daemon(WithArgs({"--token-file", path}));
  ASSERT_TRUE(daemon.ok());
  unlink(path.c_str());
  v1::StatusReply st;
  EXPECT_EQ(Client(daemon.channel()).StatusCall(&st).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Client(daemon.channel(), "wrong-token-0123456789abcdef")
                .StatusCall(&st)
                .error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  Client viewer(daemon.channel(), "view-token-0123456789abcdef");
  EXPECT_TRUE(viewer.StatusCall(&st).ok());
  grpc::Status s = viewer.SetMode("teach");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_THAT(s.error_message(), HasSubstr("operator"));
  Client op(daemon.channel(), "op-token-0123456789abcdef");
  EXPECT_TRUE(op.SetMode("teach").ok());
  EXPECT_TRUE(op.StatusCall(&st).ok());
  {
    FakeRobot wrong(daemon.channel(), "op-token-0123456789abcdef");
    EXPECT_EQ(wrong.Close().error_code(), grpc::StatusCode::PERMISSION_DENIED);
  }
  {
    FakeRobot right(daemon.channel(), "robot-token-0123456789abcdef");
    right.Frame(0, 500);
    v1::StatusReply linked;
    for (int i = 0; i < 100 && !linked.robot_linked(); ++i) {
      ASSERT_TRUE(op.StatusCall(&linked).ok());
    }
    EXPECT_TRUE(linked.robot_linked());
  }
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonIntegrationTest, MetricsCountStepsAndActions) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  ASSERT_GT(daemon.metrics_port(), 0);
  Client client(daemon.channel());
  FakeRobot robot(daemon.channel());
  WaitLinked(client);
  ASSERT_TRUE(client.SetMode("online").ok());
  robot.Frame(0, 500);
  auto cmd = robot.NextAction();
  ASSERT_TRUE(cmd);
  robot.Finished(cmd->action().command_id());
  robot.Frame(1, 500);
  ASSERT_TRUE(robot.NextAction());
  const std::string text = HttpGet(daemon.metrics_port(), "/metrics");
  EXPECT_THAT(text, HasSubstr("200 OK"));
  EXPECT_THAT(text, HasSubstr("aibo_steps_total 1\n"));
  EXPECT_THAT(text, HasSubstr("aibo_actions_total{source=\"policy\"} 2\n"));
  EXPECT_THAT(text, HasSubstr("aibo_step_latency_seconds_count 2\n"));
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonIntegrationTest, PrintConfigShowsTheEffectiveConfig) {
  // --print-config exits 0; its output parsing is covered by server_test.
  EXPECT_EQ(Daemon::RunToExit({"--print-config", "--lease-timeout-ms", "321"}), 0);
}

// --- Acknowledgement after commit, episodes, export ---

std::string RewardEntries(Client& client) {
  grpc::ClientContext ctx;
  v1::ListRewardEntriesReply reply;
  EXPECT_TRUE(client.policy->ListRewardEntries(&ctx, {}, &reply).ok());
  return reply.SerializeAsString();
}

std::string Answers(Client& client) {
  std::string all;
  for (int ball : {0, 1}) {
    for (int distance : {200, 800}) {
      v1::PolicyAnswer a;
      EXPECT_TRUE(client.Query(ball, distance, {kSearchPinkBall}, &a).ok());
      all += a.SerializeAsString();
    }
  }
  return all;
}

// A person teaches `commands` then praises (or scolds); returns once every one
// of them has been acknowledged on the teleop stream.
// Each action leads to a frame with the ball at `distance` (keep the states of
// separate calls apart, or an earlier judgement ends the episode early).
void TeachAndJudge(FakeRobot& robot, FakeTeleop& teleop, FakeDashboard& dash,
                   const std::vector<int>& commands, int distance, bool praise,
                   uint64_t* seq) {
  robot.Frame(0, 800);
  // The episode's first frame (no transition) is in before the first command.
  ASSERT_TRUE(dash.Next(
      [](const v1::Event& e) { return e.has_state() && !e.state().transition(); }));
  for (int action : commands) {
    const uint64_t s = (*seq)++;
    teleop.Command(action, s);
    auto taken = teleop.Next([s](const v1::TeleopUpdate& u) {
      return u.has_rejected() || u.has_queued() || (u.has_action() && u.seq() == s);
    });
    ASSERT_TRUE(taken);
    ASSERT_TRUE(taken->has_action()) << taken->DebugString();
    auto cmd = robot.NextAction();
    ASSERT_TRUE(cmd);
    robot.Finished(cmd->action().command_id());
    robot.Frame(1, distance);
    auto step = teleop.Next(
        [](const v1::TeleopUpdate& u) { return u.has_rejected() || u.has_step(); });
    ASSERT_TRUE(step);
    ASSERT_FALSE(step->has_rejected()) << step->rejected().message();
  }
  const uint64_t s = (*seq)++;
  praise ? teleop.Praise(s) : teleop.Scold(s);
  auto feedback = teleop.Next([s](const v1::TeleopUpdate& u) {
    return u.has_rejected() || (u.has_feedback() && u.seq() == s);
  });
  ASSERT_TRUE(feedback);
  ASSERT_FALSE(feedback->has_rejected()) << feedback->rejected().message();
}

TEST(DaemonIntegrationTest, AcknowledgedEventsSurviveKillNine) {
  TempDir state("aibod-test-state");
  v1::StatusReply acknowledged;
  std::string entries, answers;
  for (int round = 0; round < 3; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    Daemon daemon(WithStateDir(state.path()));
    ASSERT_TRUE(daemon.ok());
    Client client(daemon.channel());
    if (round > 0) {
      // Recovered from the log alone: a kill leaves no shutdown snapshot.
      v1::StatusReply recovered = client.Status();
      EXPECT_EQ(recovered.store_health(), "ok");
      EXPECT_EQ(recovered.fingerprint(), acknowledged.fingerprint());
      EXPECT_EQ(recovered.table_states(), acknowledged.table_states());
      EXPECT_EQ(recovered.remote_control_entries(),
                acknowledged.remote_control_entries());
      EXPECT_EQ(recovered.positive_final_entries(),
                acknowledged.positive_final_entries());
      EXPECT_EQ(recovered.negative_final_entries(),
                acknowledged.negative_final_entries());
      EXPECT_EQ(RewardEntries(client), entries);
      EXPECT_EQ(Answers(client), answers);
    }
    FakeDashboard dash(daemon.channel());
    FakeRobot robot(daemon.channel());
    WaitLinked(client);
    ASSERT_TRUE(client.SetMode("teach").ok());
    FakeTeleop teleop(daemon.channel());
    ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
    uint64_t seq = 1;
    // A different batch each round, so each round adds experience.
    const std::vector<int> batch = round % 2 == 0
                                       ? std::vector<int>{kSearchPinkBall, kSitDown}
                                       : std::vector<int>{kSitDown, kDoNothing, kSitDown};
    TeachAndJudge(robot, teleop, dash, batch, 200 + 200 * round, /*praise=*/round != 1,
                  &seq);
    acknowledged = client.Status();
    EXPECT_EQ(acknowledged.store_health(), "ok");
    EXPECT_GE(acknowledged.remote_control_entries(), 1u);
    entries = RewardEntries(client);
    // Each entry says what reaching it is worth: r_rc, or its verdict's +-1.
    v1::ListRewardEntriesReply listed;
    ASSERT_TRUE(listed.ParseFromString(entries));
    int finals = 0;
    for (const v1::RewardEntry& e : listed.entries()) {
      SCOPED_TRACE(e.DebugString());
      if (e.kind() == v1::REWARD_KIND_REMOTE_CONTROL) {
        EXPECT_DOUBLE_EQ(e.reward(), 0.2);
      } else {
        ++finals;
        EXPECT_DOUBLE_EQ(e.reward(),
                         e.kind() == v1::REWARD_KIND_POSITIVE_FINAL ? 1.0 : -1.0);
      }
    }
    EXPECT_GE(finals, 1);
    EXPECT_EQ(finals, acknowledged.positive_final_entries() +
                          acknowledged.negative_final_entries());
    answers = Answers(client);
    daemon.Kill();
  }
}

grpc::Status ListEpisodes(Client& client, v1::ListEpisodesReply* reply) {
  grpc::ClientContext ctx;
  return client.policy->ListEpisodes(&ctx, {}, reply);
}
grpc::Status DeleteEpisode(Client& client, uint64_t id) {
  grpc::ClientContext ctx;
  v1::DeleteEpisodeRequest req;
  req.set_id(id);
  v1::DeleteEpisodeReply reply;
  return client.policy->DeleteEpisode(&ctx, req, &reply);
}
grpc::Status Export(Client& client, const std::string& format, std::string* data) {
  grpc::ClientContext ctx;
  v1::ExportRequest req;
  req.set_format(format);
  auto reader = client.control->Export(&ctx, req);
  v1::ExportChunk chunk;
  data->clear();
  while (reader->Read(&chunk)) *data += chunk.data();
  return reader->Finish();
}

TEST(DaemonIntegrationTest, EpisodesAreListedShownExportedAndDeleted) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  Client client(daemon.channel());
  FakeDashboard dash(daemon.channel());
  FakeRobot robot(daemon.channel());
  WaitLinked(client);
  ASSERT_TRUE(client.SetMode("teach").ok());
  FakeTeleop teleop(daemon.channel());
  ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
  uint64_t seq = 1;
  TeachAndJudge(robot, teleop, dash, {kSearchPinkBall}, 200, /*praise=*/true, &seq);
  TeachAndJudge(robot, teleop, dash, {kSitDown, kSitDown}, 400, /*praise=*/false, &seq);
  robot.Frame(0, 800);  // opens a third episode
  ASSERT_TRUE(dash.Next(
      [](const v1::Event& e) { return e.has_state() && !e.state().transition(); }));
  // Once the command is acknowledged, its episode is in the log (listings read
  // committed data only).
  const uint64_t command_seq = seq++;
  teleop.Command(kSearchPinkBall, command_seq);
  auto taken = teleop.Next([command_seq](const v1::TeleopUpdate& u) {
    return u.has_rejected() || (u.has_action() && u.seq() == command_seq);
  });
  ASSERT_TRUE(taken);
  ASSERT_TRUE(taken->has_action()) << taken->DebugString();
  auto cmd = robot.NextAction();
  ASSERT_TRUE(cmd);

  v1::ListEpisodesReply list;
  grpc::Status listed = ListEpisodes(client, &list);
  ASSERT_TRUE(listed.ok()) << listed.error_message();
  ASSERT_EQ(list.episodes_size(), 3) << list.DebugString();
  const v1::EpisodeSummary first = list.episodes(0);
  const v1::EpisodeSummary second = list.episodes(1);
  const v1::EpisodeSummary open = list.episodes(2);
  EXPECT_TRUE(first.finished());
  EXPECT_EQ(first.outcome(), v1::OUTCOME_SUCCESS);
  EXPECT_EQ(first.steps(), 1u);
  EXPECT_EQ(first.mode(), "teach");
  EXPECT_TRUE(second.finished());
  EXPECT_EQ(second.outcome(), v1::OUTCOME_FAILURE);
  EXPECT_EQ(second.steps(), 2u);
  EXPECT_FALSE(open.finished());

  {
    grpc::ClientContext ctx;
    v1::GetEpisodeRequest req;
    req.set_id(second.id());
    v1::Episode shown;
    ASSERT_TRUE(client.policy->GetEpisode(&ctx, req, &shown).ok());
    EXPECT_EQ(shown.summary().SerializeAsString(), second.SerializeAsString());
  }
  {
    grpc::ClientContext ctx;
    v1::GetEpisodeRequest req;
    req.set_id(999);
    v1::Episode shown;
    grpc::Status s = client.policy->GetEpisode(&ctx, req, &shown);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_THAT(s.error_message(), HasSubstr("episode 999"));
  }

  std::string jsonl, csv, episodes_csv, none;
  ASSERT_TRUE(Export(client, "jsonl", &jsonl).ok());
  EXPECT_THAT(jsonl, HasSubstr("\"config\""));
  EXPECT_THAT(jsonl, HasSubstr("\"record\""));
  ASSERT_TRUE(Export(client, "csv", &csv).ok());
  EXPECT_THAT(csv, HasSubstr("Pink_Ball"));
  // A header and one row per observed frame: 2 + 3 + 1.
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 7) << csv;
  ASSERT_TRUE(Export(client, "episodes_csv", &episodes_csv).ok());
  EXPECT_EQ(std::count(episodes_csv.begin(), episodes_csv.end(), '\n'), 4)
      << episodes_csv;
  grpc::Status bad = Export(client, "xml", &none);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(bad.error_message(), HasSubstr("xml"));

  grpc::Status busy = DeleteEpisode(client, open.id());
  EXPECT_EQ(busy.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(busy.error_message(), HasSubstr("episode " + std::to_string(open.id())));

  // Deleting the praised episode re-derives the learner without its praise.
  EXPECT_EQ(client.Status().positive_final_entries(), 1u);
  ASSERT_TRUE(DeleteEpisode(client, first.id()).ok());
  v1::StatusReply after = client.Status();
  EXPECT_EQ(after.positive_final_entries(), 0u);
  EXPECT_EQ(after.negative_final_entries(), 1u);
  EXPECT_EQ(after.store_health(), "ok");
  ASSERT_TRUE(ListEpisodes(client, &list).ok());
  ASSERT_EQ(list.episodes_size(), 2);
  EXPECT_EQ(list.episodes(0).id(), second.id());
  grpc::Status gone = DeleteEpisode(client, first.id());
  EXPECT_EQ(gone.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(gone.error_message(), HasSubstr("episode " + std::to_string(first.id())));

  // The episode in progress goes on in the re-derived learner.
  robot.Finished(cmd->action().command_id());
  robot.Frame(1, 600);
  auto step = teleop.Next(
      [](const v1::TeleopUpdate& u) { return u.has_rejected() || u.has_step(); });
  ASSERT_TRUE(step);
  ASSERT_TRUE(step->has_step()) << step->DebugString();
  EXPECT_EQ(step->step().episode(), after.episode());
  EXPECT_EQ(step->step().step(), 1u);
  EXPECT_EQ(daemon.Stop(), 0);
}

v1::LearnerParams GetParams(Client& client) {
  grpc::ClientContext ctx;
  v1::LearnerParams p;
  EXPECT_TRUE(client.control->GetParams(&ctx, {}, &p).ok());
  return p;
}

// Live parameter changes are log records: a restart after kill -9 replays them,
// and one after SIGTERM loads them with the snapshot.
TEST(DaemonIntegrationTest, LiveParamsSurviveRestarts) {
  TempDir state("aibod-test-state");
  {
    Daemon daemon(WithStateDir(state.path()));
    ASSERT_TRUE(daemon.ok());
    Client client(daemon.channel());
    v1::LearnerParams p;
    p.set_alpha(0.5);
    p.set_gamma(0.9);
    p.set_remote_control_reward(0.25);
    ASSERT_TRUE(client.SetParams(p).ok());
    daemon.Kill();
  }
  {
    Daemon daemon(WithStateDir(state.path()));
    ASSERT_TRUE(daemon.ok());
    Client client(daemon.channel());
    v1::LearnerParams now = GetParams(client);
    EXPECT_DOUBLE_EQ(now.alpha(), 0.5);
    EXPECT_DOUBLE_EQ(now.gamma(), 0.9);
    EXPECT_DOUBLE_EQ(now.remote_control_reward(), 0.25);
    v1::LearnerParams p;
    p.set_lambda(0.5);
    ASSERT_TRUE(client.SetParams(p).ok());
    EXPECT_EQ(daemon.Stop(), 0);
  }
  {
    Daemon daemon(WithStateDir(state.path()));
    ASSERT_TRUE(daemon.ok());
    Client client(daemon.channel());
    v1::LearnerParams now = GetParams(client);
    EXPECT_DOUBLE_EQ(now.alpha(), 0.5);
    EXPECT_DOUBLE_EQ(now.lambda(), 0.5);
    EXPECT_DOUBLE_EQ(now.remote_control_reward(), 0.25);
    EXPECT_EQ(daemon.Stop(), 0);
  }
}

// Dreaming is refused outside offline mode, is a clear no-op over no episodes,
// and over taught episodes installs a table that a restart after kill -9
// reproduces.
TEST(DaemonIntegrationTest, ADreamIsInstalledAndSurvivesKillNine) {
  TempDir state("aibod-test-state");
  uint64_t dreamt = 0;
  std::string answers;
  {
    Daemon daemon(WithStateDir(state.path()));
    ASSERT_TRUE(daemon.ok());
    Client client(daemon.channel());
    grpc::Status s;
    EXPECT_TRUE(client.Dream({}, &s).empty());
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_THAT(s.error_message(), HasSubstr("offline"));

    ASSERT_TRUE(client.SetMode("offline").ok());
    std::vector<v1::DreamProgress> empty = client.Dream({}, &s);
    ASSERT_TRUE(s.ok()) << s.error_message();
    ASSERT_FALSE(empty.empty());
    EXPECT_EQ(empty.back().phase(), "empty");
    EXPECT_FALSE(empty.back().installed());
    EXPECT_THAT(empty.back().message(), HasSubstr("nothing to dream over"));

    FakeDashboard dash(daemon.channel());
    FakeRobot robot(daemon.channel());
    WaitLinked(client);
    ASSERT_TRUE(client.SetMode("teach").ok());
    FakeTeleop teleop(daemon.channel());
    ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
    uint64_t seq = 1;
    TeachAndJudge(robot, teleop, dash, {kSearchPinkBall, kSitDown}, 200, true, &seq);
    TeachAndJudge(robot, teleop, dash, {kSitDown, kSearchPinkBall}, 800, false, &seq);
    ASSERT_TRUE(client.SetMode("offline").ok());
    const uint64_t before = client.Status().fingerprint();

    v1::StartDreamingRequest req;
    req.set_sweeps(30);
    req.set_model_replay(true);
    std::vector<v1::DreamProgress> progress = client.Dream(req, &s);
    ASSERT_TRUE(s.ok()) << s.error_message();
    ASSERT_GE(progress.size(), 2u);  // progress, then the end
    EXPECT_FALSE(progress.front().done());
    const v1::DreamProgress& last = progress.back();
    EXPECT_TRUE(last.done());
    EXPECT_EQ(last.phase(), "installed") << last.DebugString();
    EXPECT_TRUE(last.installed());
    EXPECT_EQ(last.episodes(), 2u);
    EXPECT_EQ(last.transitions(), 4u);
    EXPECT_GT(last.updates(), 0u);
    EXPECT_GT(last.planning_updates(), 0u);
    dreamt = client.Status().fingerprint();
    EXPECT_NE(dreamt, before);
    answers = Answers(client);
    daemon.Kill();
  }
  {
    Daemon daemon(WithStateDir(state.path()));
    ASSERT_TRUE(daemon.ok());
    Client client(daemon.channel());
    EXPECT_EQ(client.Status().fingerprint(), dreamt);
    EXPECT_EQ(Answers(client), answers);
    EXPECT_EQ(daemon.Stop(), 0);
  }
}

// While a dream runs, whatever would change the learner is refused; a cancel
// leaves the table as it was; SIGTERM during a dream still exits 0.
TEST(DaemonIntegrationTest, ACancelledDreamLeavesTheTable) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  Client client(daemon.channel());
  FakeDashboard dash(daemon.channel());
  FakeRobot robot(daemon.channel());
  WaitLinked(client);
  ASSERT_TRUE(client.SetMode("teach").ok());
  uint64_t seq = 1;
  {
    FakeTeleop teleop(daemon.channel());
    ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
    TeachAndJudge(robot, teleop, dash, {kSearchPinkBall, kSitDown}, 200, true, &seq);
  }
  ASSERT_TRUE(client.SetMode("offline").ok());
  const uint64_t before = client.Status().fingerprint();

  // Tolerance 0 never converges: the pass limit is hours away.
  v1::StartDreamingRequest endless;
  endless.set_sweeps(100000000);
  endless.set_tolerance(0);
  endless.set_rbf(true);
  {
    grpc::ClientContext ctx;
    auto reader = client.control->StartDreaming(&ctx, endless);
    v1::DreamProgress p;
    ASSERT_TRUE(reader->Read(&p));
    EXPECT_FALSE(p.done());

    grpc::Status s = client.SetMode("teach");
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_THAT(s.error_message(), HasSubstr("dreaming"));
    v1::LearnerParams alpha;
    alpha.set_alpha(0.4);
    s = client.SetParams(alpha);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_THAT(s.error_message(), HasSubstr("dream"));
    grpc::Status second;
    EXPECT_TRUE(client.Dream({}, &second).empty());
    EXPECT_EQ(second.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_THAT(second.error_message(), HasSubstr("running"));

    grpc::ClientContext cctx;
    v1::CancelDreamingReply reply;
    ASSERT_TRUE(client.control->CancelDreaming(&cctx, {}, &reply).ok());
    EXPECT_TRUE(reply.cancelled());
    while (reader->Read(&p)) {
    }
    EXPECT_TRUE(reader->Finish().ok());
    EXPECT_TRUE(p.done());
    EXPECT_EQ(p.phase(), "cancelled");
    EXPECT_FALSE(p.installed());
  }
  EXPECT_EQ(client.Status().fingerprint(), before);
  ASSERT_TRUE(client.SetMode("teach").ok());

  // A bad request names the field.
  ASSERT_TRUE(client.SetMode("offline").ok());
  v1::StartDreamingRequest bad;
  bad.add_rbf_width(1);
  bad.add_rbf_width(-1);
  grpc::Status s;
  EXPECT_TRUE(client.Dream(bad, &s).empty());
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("rbf_width"));

  // SIGTERM mid-dream: the dream is cancelled and aibod exits 0.
  grpc::ClientContext ctx;
  auto reader = client.control->StartDreaming(&ctx, endless);
  v1::DreamProgress p;
  ASSERT_TRUE(reader->Read(&p));
  EXPECT_EQ(daemon.Stop(), 0);
}

// A person's stop halts the action in flight at once, learns nothing across it
// and drops a queued command; with nothing in flight it is answered all the same.
TEST(DaemonIntegrationTest, ATeleopStopHaltsTheRobotAndLearnsNothing) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  Client client(daemon.channel());
  FakeRobot robot(daemon.channel());
  WaitLinked(client);
  ASSERT_TRUE(client.SetMode("teach").ok());
  FakeTeleop teleop(daemon.channel());
  ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
  robot.Frame(0, 800);
  WaitForState(client);
  const uint64_t before = client.Status().fingerprint();

  teleop.Command(kSearchPinkBall, 1);
  auto cmd = robot.NextAction();
  ASSERT_TRUE(cmd);
  teleop.Command(kSitDown, 2);  // queued behind the running action
  ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_queued(); }));
  teleop.Stop(3);
  auto stop = robot.Next([](const v1::RobotCommand& c) { return c.has_stop(); });
  ASSERT_TRUE(stop);
  EXPECT_THAT(stop->stop().reason(), HasSubstr("teleop stop"));
  auto stopped = teleop.Next([](const v1::TeleopUpdate& u) { return u.has_stopped(); });
  ASSERT_TRUE(stopped);
  EXPECT_EQ(stopped->seq(), 3u);
  EXPECT_EQ(stopped->stopped().command_id(), cmd->action().command_id());
  EXPECT_TRUE(stopped->stopped().dropped_queued());
  // The robot reports the abandoned action and a new frame: no transition is
  // learnt, and the dropped command never runs.
  robot.Finished(cmd->action().command_id());
  robot.Frame(1, 200);
  teleop.Stop(4);
  auto idle = teleop.Next([](const v1::TeleopUpdate& u) { return u.has_stopped(); });
  ASSERT_TRUE(idle);
  EXPECT_EQ(idle->stopped().command_id(), 0u);
  EXPECT_FALSE(idle->stopped().dropped_queued());
  EXPECT_FALSE(
      robot.inbox.WaitFor([](const v1::RobotCommand& c) { return c.has_action(); },
                          std::chrono::milliseconds(300)));
  v1::StatusReply now = client.Status();
  EXPECT_EQ(now.step(), 0u);
  EXPECT_EQ(now.remote_control_entries(), 0u);
  EXPECT_EQ(now.fingerprint(), before);
  EXPECT_EQ(daemon.Stop(), 0);
}

}  // namespace
}  // namespace aibo::testing
