// End to end with four real processes: aibod (daemon_harness), aibo-sim,
// rcode-bridge between them, and this test as the teacher on Teleop. Teaches a
// three-action sequence, lets the robot perform it online, and kills the bridge
// mid-episode to check that nothing is learnt across the gap.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <vector>

#include "aibo/v1/sim.grpc.pb.h"
#include "tests/integration/daemon_harness.h"

extern char** environ;

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using std::chrono::milliseconds;

constexpr int kSitDown = 1;
constexpr int kWalkForward = 4;
constexpr int kTurnLeft = 9;
const std::vector<int> kSequence = {kTurnLeft, kWalkForward, kSitDown};

// A child process; stdout piped when asked.
class Process {
 public:
  ~Process() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      Wait();
    }
    if (out_fd_ >= 0) close(out_fd_);
  }
  bool Start(const std::string& bin, std::vector<std::string> args, bool pipe_stdout) {
    int fds[2] = {-1, -1};
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    if (pipe_stdout) {
      if (pipe(fds) != 0) return false;
      posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
      posix_spawn_file_actions_addclose(&actions, fds[0]);
    }
    args.insert(args.begin(), bin);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int rc =
        posix_spawn(&pid_, bin.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (pipe_stdout) {
      close(fds[1]);
      out_fd_ = fds[0];
    }
    return rc == 0;
  }
  // The next stdout line; "" on EOF or after a generous timeout.
  std::string ReadLine() {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    for (;;) {
      const size_t nl = buf_.find('\n');
      if (nl != std::string::npos) {
        std::string line = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        return line;
      }
      const auto left = std::chrono::duration_cast<milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return "";
      pollfd p{out_fd_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left.count())) <= 0) return "";
      char chunk[512];
      const ssize_t n = read(out_fd_, chunk, sizeof chunk);
      if (n <= 0) return "";
      buf_.append(chunk, static_cast<size_t>(n));
    }
  }
  void Signal(int sig) {
    if (pid_ > 0) kill(pid_, sig);
  }
  // Waits for the exit; the exit code, or -signal.
  int Wait() {
    int status = 0;
    const pid_t pid = pid_;
    pid_ = -1;
    if (pid <= 0 || waitpid(pid, &status, 0) != pid) return -1000;
    if (WIFEXITED(status)) return WEXITSTATUS(status);
    if (WIFSIGNALED(status)) return -WTERMSIG(status);
    return -1000;
  }

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
  std::string buf_;
};

// "aibo-sim listening on 127.0.0.1:PORT" -> "127.0.0.1:PORT".
std::string AddressIn(const std::string& line) {
  return line.substr(line.rfind(' ') + 1);
}

class BridgeEndToEndTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(daemon_.ok());
    ASSERT_TRUE(sim_.Start(AIBO_SIM_BIN,
                           {"--port", "0", "--control-listen", "127.0.0.1:0", "--speed",
                            "max", "--no-ball", "--noise", "0", "--seed", "1"},
                           true));
    const std::string rcode = sim_.ReadLine();
    ASSERT_NE(rcode.find("listening on"), std::string::npos) << rcode;
    robot_address_ = AddressIn(rcode);
    const std::string control = sim_.ReadLine();
    ASSERT_NE(control.find("control on"), std::string::npos) << control;
    world_ = v1::SimWorld::NewStub(
        grpc::CreateChannel(AddressIn(control), grpc::InsecureChannelCredentials()));
    control_ = v1::Control::NewStub(daemon_.channel());
    StartBridge();
  }
  void TearDown() override {
    bridge_.Signal(SIGTERM);
    EXPECT_EQ(bridge_.Wait(), 0);
    sim_.Signal(SIGTERM);
    EXPECT_EQ(sim_.Wait(), 0);
    EXPECT_EQ(daemon_.Stop(), 0);
  }

  void StartBridge() {
    ASSERT_TRUE(bridge_.Start(RCODE_BRIDGE_BIN,
                              {"--robot", robot_address_, "--aibod", daemon_.address(),
                               "--actions", AIBO_ACTIONS_TOML, "--frame-rate", "20"},
                              false));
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
  Process sim_, bridge_;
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
  bridge_.Signal(SIGKILL);
  EXPECT_EQ(bridge_.Wait(), -SIGKILL);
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
