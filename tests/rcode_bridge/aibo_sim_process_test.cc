// Starts the real aibo-sim binary on port 0, reads the port it prints, talks
// R-CODE (and SimWorld gRPC) to it and stops it with SIGTERM.
#include <fcntl.h>
#include <grpcpp/grpcpp.h>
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
#include "tests/rcode_bridge/rcode_test_client.h"

extern char** environ;

namespace aibo {
namespace {

using aibo::testing::RcodeTestClient;

class AiboSimProcess {
 public:
  // Starts aibo-sim with args; false when it could not be spawned.
  bool Start(std::vector<std::string> args) {
    int fds[2];
    if (pipe(fds) != 0) return false;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    args.insert(args.begin(), AIBO_SIM_BIN);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int rc =
        posix_spawn(&pid_, AIBO_SIM_BIN, &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    stdout_fd_ = fds[0];
    return rc == 0;
  }

  // The next stdout line, or "" after timeout or EOF.
  std::string ReadLine(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      const size_t nl = out_.find('\n');
      if (nl != std::string::npos) {
        std::string line = out_.substr(0, nl);
        out_.erase(0, nl + 1);
        return line;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return "";
      pollfd p{stdout_fd_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left.count())) <= 0) return "";
      char buf[512];
      const ssize_t n = read(stdout_fd_, buf, sizeof buf);
      if (n <= 0) return "";
      out_.append(buf, static_cast<size_t>(n));
    }
  }

  // Sends sig and waits up to timeout; the wait status, or -1 on timeout.
  int SignalAndWait(int sig,
                    std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    kill(pid_, sig);
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return status;
      }
      usleep(10000);
    }
    return -1;
  }

  ~AiboSimProcess() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (stdout_fd_ >= 0) close(stdout_fd_);
  }

 private:
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string out_;
};

uint16_t PortFrom(const std::string& line) {
  const std::string prefix = "aibo-sim listening on 127.0.0.1:";
  if (!line.starts_with(prefix)) return 0;
  return static_cast<uint16_t>(std::stoi(line.substr(prefix.size())));
}

TEST(AiboSimProcessTest, ServesRcodeOnAnEphemeralPortAndStopsOnSigterm) {
  AiboSimProcess sim;
  ASSERT_TRUE(sim.Start({"--port", "0", "--speed", "max", "--seed", "3", "--noise", "0",
                         "--ball", "750,900", "--pat-at", "0"}));
  const std::string line = sim.ReadLine();
  const uint16_t port = PortFrom(line);
  ASSERT_NE(port, 0) << "stdout said: " << line;

  RcodeTestClient c;
  ASSERT_TRUE(c.Connect(port));
  ASSERT_EQ(c.ReadBanner().back(), "<ACK>");
  EXPECT_EQ(c.Command("PLAY:ACTION:WALK:0:100"), "");
  EXPECT_EQ(c.Query("GET:Wait"), "0");
  // Start (750, 250) facing the back wall, walked to 350: the ball 450 mm ahead
  // of the camera, the pat scheduled at time 0 already latched.
  EXPECT_EQ(c.Query("PRINT:\"%d %d %d\":Pink_Ball:Head_Pat:Pink_Ball_H"), "1 1 0");
  EXPECT_EQ(c.Command("PLAY:ACTION:NOPE"), "ERROR: [NOPE] is not defined.");

  RcodeTestClient second;
  ASSERT_TRUE(second.Connect(port));
  EXPECT_EQ(second.NextText(), "ERROR: busy, another client is connected");

  const int status = sim.SignalAndWait(SIGTERM);
  ASSERT_NE(status, -1) << "aibo-sim did not exit after SIGTERM";
  ASSERT_TRUE(WIFEXITED(status)) << "status " << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

// The port of "aibo-sim control on 127.0.0.1:PORT", or 0.
uint16_t ControlPortFrom(const std::string& line) {
  const std::string prefix = "aibo-sim control on 127.0.0.1:";
  if (!line.starts_with(prefix)) return 0;
  return static_cast<uint16_t>(std::stoi(line.substr(prefix.size())));
}

TEST(AiboSimProcessTest, ServesSimWorldOverGrpcWhenAskedAndStopsOnSigterm) {
  AiboSimProcess sim;
  ASSERT_TRUE(sim.Start({"--port", "0", "--control-listen", "127.0.0.1:0", "--speed",
                         "max", "--noise", "0", "--ball", "750,900"}));
  const std::string rcode_line = sim.ReadLine();
  ASSERT_NE(PortFrom(rcode_line), 0) << "stdout said: " << rcode_line;
  const std::string control_line = sim.ReadLine();
  const uint16_t control_port = ControlPortFrom(control_line);
  ASSERT_NE(control_port, 0) << "stdout said: " << control_line;

  auto stub = aibo::v1::SimWorld::NewStub(grpc::CreateChannel(
      "127.0.0.1:" + std::to_string(control_port), grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  aibo::v1::GroundTruth truth;
  const grpc::Status s =
      stub->GetGroundTruth(&ctx, aibo::v1::GroundTruthRequest{}, &truth);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_DOUBLE_EQ(truth.pose().x_m(), 0.75);
  EXPECT_DOUBLE_EQ(truth.pose().y_m(), 0.25);
  EXPECT_TRUE(truth.ball_present());
  EXPECT_DOUBLE_EQ(truth.ball().y_m(), 0.9);
  EXPECT_EQ(truth.posture(), "standing");

  const int status = sim.SignalAndWait(SIGTERM);
  ASSERT_NE(status, -1) << "aibo-sim did not exit after SIGTERM";
  ASSERT_TRUE(WIFEXITED(status)) << "status " << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(AiboSimProcessTest, RefusesANonLoopbackControlAddress) {
  AiboSimProcess sim;
  ASSERT_TRUE(sim.Start({"--port", "0", "--control-listen", "0.0.0.0:0"}));
  EXPECT_EQ(sim.ReadLine(), "");  // exits before printing a port
  const int status = sim.SignalAndWait(0);
  ASSERT_TRUE(status != -1 && WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
}

TEST(AiboSimProcessTest, SigintAlsoExitsCleanlyWithoutClients) {
  AiboSimProcess sim;
  ASSERT_TRUE(sim.Start({"--port", "0"}));
  ASSERT_NE(PortFrom(sim.ReadLine()), 0);
  const int status = sim.SignalAndWait(SIGINT);
  ASSERT_TRUE(status != -1 && WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(AiboSimProcessTest, BadFlagsFailWithoutListening) {
  AiboSimProcess sim;
  ASSERT_TRUE(sim.Start({"--port", "0", "--speed", "fast"}));
  EXPECT_EQ(sim.ReadLine(), "");  // exits before printing a port
  const int status = sim.SignalAndWait(0);
  ASSERT_TRUE(status != -1 && WIFEXITED(status));
  EXPECT_NE(WEXITSTATUS(status), 0);
}

}  // namespace
}  // namespace aibo
