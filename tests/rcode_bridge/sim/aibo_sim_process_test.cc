// Starts the real aibo-sim binary on port 0, reads the port it prints, talks
// R-CODE (and SimWorld gRPC) to it and stops it with SIGTERM.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "aibo/v1/sim.grpc.pb.h"
#include "common/child_process.h"
#include "tests/rcode_bridge/proc_status.h"
#include "tests/rcode_bridge/sim/rcode_test_client.h"

namespace aibo {
namespace {

using aibo::testing::kRssMeasuresOurCode;
using aibo::testing::LimitDescriptors;
using aibo::testing::LowestFreeFd;
using aibo::testing::OpenFds;
using aibo::testing::RcodeTestClient;
using aibo::testing::VmRssKib;

class AiboSimProcess {
 public:
  // Starts aibo-sim with args, its stdout piped; false when it could not.
  bool Start(std::vector<std::string> args) {
    ChildOptions o;
    o.args = std::move(args);
    o.stdout_to = ChildOptions::Stdout::kPipe;
    StatusOr<std::unique_ptr<ChildProcess>> c = ChildProcess::Start(AIBO_SIM_BIN, o);
    if (!c.ok()) return false;
    child_ = std::move(*c);
    return true;
  }

  pid_t pid() const { return child_->pid(); }

  // The next stdout line, or "" after timeout or EOF.
  std::string ReadLine(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    StatusOr<std::string> line = child_->ReadLine(timeout);
    return line.ok() ? *line : "";
  }

  // Sends sig (0: none) and waits up to timeout; the exit code (-signal when
  // a signal ended it), or nullopt on timeout.
  std::optional<int> SignalAndWait(
      int sig, std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    if (sig != 0) child_->Signal(sig);
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (!child_->Running()) return child_->Wait();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return std::nullopt;
  }

  // SignalAndWait, expecting aibo-sim to exit by itself rather than be ended
  // by the signal: its exit code, or nullopt when it did not exit in time.
  std::optional<int> ExitCodeAfter(int sig) {
    const std::optional<int> code = SignalAndWait(sig);
    EXPECT_TRUE(code.has_value()) << "aibo-sim did not exit";
    EXPECT_GE(code.value_or(0), 0) << "aibo-sim was killed by a signal";
    return code;
  }

 private:
  std::unique_ptr<ChildProcess> child_;
};

// The lines aibo-sim prints for its R-CODE port and its SimWorld control port.
constexpr std::string_view kRcodeLine = "aibo-sim listening on 127.0.0.1:";
constexpr std::string_view kControlLine = "aibo-sim control on 127.0.0.1:";

// The port of `line` when it is `prefix` followed by one, or 0.
uint16_t PortFrom(const std::string& line, std::string_view prefix = kRcodeLine) {
  if (!line.starts_with(prefix)) return 0;
  return static_cast<uint16_t>(std::stoi(line.substr(prefix.size())));
}

// Starts sim with args (which say --port 0) and returns the R-CODE port it
// prints; 0 when it did not start.
uint16_t Serve(AiboSimProcess& sim, std::vector<std::string> args) {
  return sim.Start(std::move(args)) ? PortFrom(sim.ReadLine()) : 0;
}

TEST(AiboSimProcessTest, ServesRcodeOnAnEphemeralPortAndStopsOnSigterm) {
  AiboSimProcess sim;
  ASSERT_TRUE(sim.Start({"--port", "0", "--speed", "max", "--seed", "3", "--noise", "0",
                         "--ball", "750,900", "--pat-at", "0"}));
  const std::string line = sim.ReadLine();
  const uint16_t port = PortFrom(line);
  ASSERT_NE(port, 0) << "stdout said: " << line;

  RcodeTestClient c;
  ASSERT_TRUE(c.ConnectPastBanner(port));
  EXPECT_EQ(c.Command("PLAY:ACTION:WALK:0:100"), "");
  EXPECT_EQ(c.Query("GET:Wait"), "0");
  // Start (750, 250) facing the back wall, walked to 350: the ball 450 mm ahead
  // of the camera, the pat scheduled at time 0 already latched.
  EXPECT_EQ(c.Query("PRINT:\"%d %d %d\":Pink_Ball:Head_Pat:Pink_Ball_H"), "1 1 0");
  EXPECT_EQ(c.Command("PLAY:ACTION:NOPE"), "ERROR: [NOPE] is not defined.");

  RcodeTestClient second;
  ASSERT_TRUE(second.Connect(port));
  EXPECT_EQ(second.NextText(), "ERROR: busy, another client is connected");

  EXPECT_EQ(sim.ExitCodeAfter(SIGTERM), 0);
}

TEST(AiboSimProcessTest, NumbersOutOfRangeAreErrorsNamingThemAndTheRobotGoesOn) {
  AiboSimProcess sim;
  const uint16_t port = Serve(sim, {"--port", "0", "--speed", "max", "--noise", "0"});
  ASSERT_NE(port, 0);
  RcodeTestClient c;
  ASSERT_TRUE(c.ConnectPastBanner(port));
  EXPECT_EQ(c.Command("PLAY:ACTION:TURN:9000000000000000000"),
            "ERROR: [9000000000000000000] is out of range (-2147483648..2147483647)");
  EXPECT_EQ(c.Command("PLAY:ACTION:TURN:1000000"),
            "ERROR: turn angle 1e+06 deg is outside -3600..3600 deg");
  EXPECT_EQ(c.Command("PLAY:MWCID:4294967296"),
            "ERROR: [4294967296] is out of range (-2147483648..2147483647)");
  EXPECT_EQ(c.Query("GET:Wait"), "0");
  EXPECT_EQ(c.Command("PLAY:ACTION:TURN:30"), "");
  EXPECT_EQ(c.Query("GET:Wait"), "0");
  EXPECT_EQ(sim.ExitCodeAfter(SIGTERM), 0);
}

// Sends `count` lines made by line(i), in batches each followed by a fence
// comment, and returns how many replies started with `error` (-1 when a
// batch's fence did not come back).
template <typename MakeLine>
long SendCountingErrors(RcodeTestClient& c, long count, MakeLine line,
                        std::string_view error) {
  constexpr long kBatch = 2000;
  long errors = 0;
  for (long first = 0; first < count; first += kBatch) {
    std::string batch;
    for (long i = first; i < std::min(count, first + kBatch); ++i)
      batch += line(i) + "\n";
    c.Send(batch + "// fence\n");
    const long n = c.CountUntil("// fence", error);
    if (n < 0) return -1;
    errors += n;
  }
  return errors;
}

TEST(AiboSimProcessTest, VariablesAndQueuedActionsAreCappedAndCostNoMemory) {
  AiboSimProcess sim;
  const uint16_t port = Serve(sim, {"--port", "0", "--speed", "1", "--noise", "0"});
  ASSERT_NE(port, 0);
  const long idle_kib = VmRssKib(sim.pid());
  ASSERT_GT(idle_kib, 0);
  {
    RcodeTestClient c;
    ASSERT_TRUE(c.ConnectPastBanner(port));
    // Uncapped, 300,000 variables cost the simulator about 23 MB.
    const std::string full = "ERROR: variable table is full (1000 variables); ";
    EXPECT_EQ(
        SendCountingErrors(
            c, 300000, [](long i) { return "SET:v" + std::to_string(i) + ":1"; }, full),
        299000);
    EXPECT_EQ(c.Command("SET:another:1"), full + "[another] is not set");
    EXPECT_EQ(c.Query("GET:v999"), "1");
    // At real speed the first SIT runs for seconds: 64 queue behind it.
    EXPECT_EQ(SendCountingErrors(
                  c, 20000, [](long) { return std::string("PLAY:ACTION:SIT"); },
                  "ERROR: action queue is full (64 actions)"),
              20000 - 65);
    EXPECT_EQ(c.Query("GET:Wait"), "65");
    if (kRssMeasuresOurCode) {
      EXPECT_LT(VmRssKib(sim.pid()) - idle_kib, 8 * 1024);
    }
    c.SendLine("@DISS");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // The variables belong to the robot and stay, but 1000 are small.
  if (kRssMeasuresOurCode) {
    EXPECT_LT(VmRssKib(sim.pid()), idle_kib * 11 / 10) << "idle " << idle_kib << " KiB";
  }
  EXPECT_EQ(sim.ExitCodeAfter(SIGTERM), 0);
}

// The limits come from the config file's [limits] too, and a flag overrides
// the file's value.
TEST(AiboSimProcessTest, TheConfigFileSetsTheLimitsAndFlagsOverrideIt) {
  const std::string path = ::testing::TempDir() + "aibo_sim_limits.toml";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("[limits]\nmax_variables = 2\nmax_queued_actions = 1\n", f);
    std::fclose(f);
  }
  {
    AiboSimProcess sim;
    const uint16_t port =
        Serve(sim, {"--port", "0", "--speed", "1", "--noise", "0", "--config", path});
    ASSERT_NE(port, 0);
    RcodeTestClient c;
    ASSERT_TRUE(c.ConnectPastBanner(port));
    EXPECT_EQ(c.Command("SET:a:1"), "");
    EXPECT_EQ(c.Command("SET:b:1"), "");
    EXPECT_EQ(c.Command("SET:c:1"),
              "ERROR: variable table is full (2 variables); [c] is not set");
    EXPECT_EQ(c.Command("PLAY:ACTION:SIT"), "");  // runs
    EXPECT_EQ(c.Command("PLAY:ACTION:SIT"), "");  // queued
    EXPECT_EQ(c.Command("PLAY:ACTION:SIT"), "ERROR: action queue is full (1 actions)");
    c.SendLine("@DISS");
    EXPECT_EQ(sim.ExitCodeAfter(SIGTERM), 0);
  }
  AiboSimProcess sim;
  const uint16_t port = Serve(
      sim, {"--port", "0", "--speed", "1", "--config", path, "--max-variables", "3"});
  ASSERT_NE(port, 0);
  RcodeTestClient c;
  ASSERT_TRUE(c.ConnectPastBanner(port));
  for (const char* line : {"SET:a:1", "SET:b:1", "SET:c:1"})
    EXPECT_EQ(c.Command(line), "");
  EXPECT_EQ(c.Command("SET:d:1"),
            "ERROR: variable table is full (3 variables); [d] is not set");
  c.SendLine("@DISS");
  EXPECT_EQ(sim.ExitCodeAfter(SIGTERM), 0);
}

TEST(AiboSimProcessTest, AClientThatDoesNotReadIsHeldBackAndLosesNoReply) {
  AiboSimProcess sim;
  const uint16_t port =
      Serve(sim, {"--port", "0", "--speed", "max", "--reply-buffer-kib", "64"});
  ASSERT_NE(port, 0);
  const long idle_kib = VmRssKib(sim.pid());
  {
    RcodeTestClient c;
    ASSERT_TRUE(c.ConnectPastBanner(port));
    // Unbounded, the simulator read all 40 MB and held 70 MB of replies.
    constexpr std::string_view kLine = "GET:Distance\n";
    const size_t sent = c.SendUntilStalled(kLine, 40'000'000, std::chrono::seconds(1));
    EXPECT_LT(sent, 40'000'000u) << "the simulator read everything";
    if (kRssMeasuresOurCode) {
      EXPECT_LT(VmRssKib(sim.pid()) - idle_kib, 16 * 1024);
    }
    // Every whole line sent is answered once the client reads: echo and value.
    const long lines = static_cast<long>(sent / kLine.size());
    long echoes = 0, values = 0;
    while (echoes + values < 2 * lines) {
      const auto e = c.Next(std::chrono::seconds(10));
      if (!e) break;
      (e->text == "GET:Distance" ? echoes : values) += 1;
    }
    EXPECT_EQ(echoes, lines);
    EXPECT_EQ(values, lines);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  if (kRssMeasuresOurCode) {
    EXPECT_LT(VmRssKib(sim.pid()), idle_kib * 11 / 10) << "idle " << idle_kib << " KiB";
  }
  EXPECT_EQ(sim.ExitCodeAfter(SIGTERM), 0);
}

TEST(AiboSimProcessTest, IdleClientsAndClientsThatStopReadingAreClosed) {
  AiboSimProcess sim;
  const uint16_t port = Serve(sim, {"--port", "0", "--speed", "max", "--idle-timeout",
                                    "0.5", "--reply-buffer-kib", "16"});
  ASSERT_NE(port, 0);
  RcodeTestClient busy;
  ASSERT_TRUE(busy.ConnectPastBanner(port));
  for (int i = 0; i < 8; ++i) {  // a line every 200 ms keeps it connected
    ASSERT_EQ(busy.Query("GET:Wait"), "0");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  EXPECT_EQ(busy.NextText(std::chrono::seconds(5)), "ERROR: no line for 0.5 s, closing");
  EXPECT_EQ(busy.NextText(), "<none>");
  EXPECT_TRUE(busy.closed());

  RcodeTestClient deaf;
  ASSERT_TRUE(deaf.ConnectPastBanner(port));
  deaf.SendUntilStalled("GET:Distance\n", 40'000'000, std::chrono::seconds(1));
  while (deaf.Next(std::chrono::seconds(5))) {  // the replies it was sent, then the close
  }
  EXPECT_TRUE(deaf.closed());
  RcodeTestClient next;  // the slot is free again once the deaf one is dropped
  ASSERT_TRUE(next.ConnectPastBanner(port));
  EXPECT_EQ(next.Query("GET:Wait"), "0");
  EXPECT_EQ(sim.ExitCodeAfter(SIGTERM), 0);
}

TEST(AiboSimProcessTest, OutOfDescriptorsTurnsClientsAwayAndServesAgainAtOnce) {
  AiboSimProcess sim;
  const uint16_t port = Serve(sim, {"--port", "0", "--speed", "max"});
  ASSERT_NE(port, 0);
  auto first = std::make_unique<RcodeTestClient>();
  ASSERT_TRUE(first->ConnectPastBanner(port));
  // No descriptor left for another connection.
  const int fds = OpenFds(sim.pid());
  ASSERT_GT(fds, 0);
  ASSERT_TRUE(LimitDescriptors(sim.pid(), static_cast<rlim_t>(LowestFreeFd(sim.pid()))));
  // Unguarded, each of these hung unanswered while the accept loop spun.
  for (int i = 0; i < 10; ++i) {
    RcodeTestClient flood;
    ASSERT_TRUE(flood.Connect(port));
    EXPECT_EQ(flood.NextText(std::chrono::seconds(2)),
              "ERROR: busy, out of file descriptors");
    EXPECT_EQ(flood.NextText(std::chrono::seconds(2)), "<none>");
    EXPECT_TRUE(flood.closed());
  }
  // None of the flood's descriptors is kept (the spare may be out, in use
  // for turning the next one away, until a descriptor frees).
  EXPECT_LE(OpenFds(sim.pid()), fds);
  EXPECT_EQ(first->Query("GET:Wait"), "0");
  first->SendLine("@DISS");
  first.reset();

  // Once aibo-sim has closed its descriptor (it sees the client go on its
  // own time: a client that connected before that would still be turned
  // away), the next client is served (how soon is a figure for a benchmark;
  // on a loaded machine it can take more than a second).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (OpenFds(sim.pid()) >= fds && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_LT(OpenFds(sim.pid()), fds) << "aibo-sim kept the first client's descriptor";
  RcodeTestClient next;
  ASSERT_TRUE(next.Connect(port));
  EXPECT_NE(next.NextText(std::chrono::seconds(10)), "<none>");
  EXPECT_EQ(next.ReadBanner().back(), "<ACK>");
  EXPECT_EQ(next.Query("GET:Wait"), "0");
  EXPECT_EQ(sim.ExitCodeAfter(SIGTERM), 0);
}

TEST(AiboSimProcessTest, ServesSimWorldOverGrpcWhenAskedAndStopsOnSigterm) {
  AiboSimProcess sim;
  ASSERT_TRUE(sim.Start({"--port", "0", "--control-listen", "127.0.0.1:0", "--speed",
                         "max", "--noise", "0", "--ball", "750,900"}));
  const std::string rcode_line = sim.ReadLine();
  ASSERT_NE(PortFrom(rcode_line), 0) << "stdout said: " << rcode_line;
  const std::string control_line = sim.ReadLine();
  const uint16_t control_port = PortFrom(control_line, kControlLine);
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

  EXPECT_EQ(sim.ExitCodeAfter(SIGTERM), 0);
}

TEST(AiboSimProcessTest, RefusesANonLoopbackControlAddress) {
  AiboSimProcess sim;
  ASSERT_TRUE(sim.Start({"--port", "0", "--control-listen", "0.0.0.0:0"}));
  EXPECT_EQ(sim.ReadLine(), "");  // exits before printing a port
  EXPECT_EQ(sim.ExitCodeAfter(0), 2);
}

TEST(AiboSimProcessTest, SigintAlsoExitsCleanlyWithoutClients) {
  AiboSimProcess sim;
  ASSERT_TRUE(sim.Start({"--port", "0"}));
  ASSERT_NE(PortFrom(sim.ReadLine()), 0);
  EXPECT_EQ(sim.ExitCodeAfter(SIGINT), 0);
}

TEST(AiboSimProcessTest, BadFlagsFailWithoutListening) {
  AiboSimProcess sim;
  ASSERT_TRUE(sim.Start({"--port", "0", "--speed", "fast"}));
  EXPECT_EQ(sim.ReadLine(), "");  // exits before printing a port
  const std::optional<int> code = sim.ExitCodeAfter(0);
  ASSERT_TRUE(code.has_value());
  EXPECT_NE(*code, 0);
}

}  // namespace
}  // namespace aibo
