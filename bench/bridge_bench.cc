// bridge_bench: loop latency of the whole robot loop on loopback.
//
// A sensor change in the in-process simulator (aibo_sim's SimControl and
// RcodeServer) to the R-CODE command for the chosen action arriving back at
// it, through a real rcode-bridge process and a real aibod process in online
// mode. The R-CODE server has no statement hook, so the arrival of a command is
// detected by polling SimControl::GetGroundTruth() in a tight loop for a new
// running action (or a new pending action, or a new song).
//
// Usage: bridge_bench [--iterations N]   (default 200; gives up after 60 s)
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"
#include "bench/bench_process.h"
#include "common/child_process.h"
#include "rcode_bridge/sim/rcode_server.h"
#include "rcode_bridge/sim/sim_control.h"

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kSimSpeed = 50.0;

// A fingerprint of "which commands have arrived": changes when a new action
// starts running or is queued, or a song starts.
struct Seen {
  bool running = false;
  int pending = 0;
  int songs = 0;
};

Seen Look(aibo::sim::SimControl& sim) {
  aibo::StatusOr<aibo::sim::GroundTruth> gt = sim.GetGroundTruth();
  if (!gt.ok()) return {};
  return {gt->running_action.has_value(), gt->pending_actions, gt->songs_started};
}

}  // namespace

using aibo::bench::Percentile;

int main(int argc, char** argv) {
  int iterations = 200;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--iterations" && i + 1 < argc) {
      iterations = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--iterations N]\n", argv[0]);
      return 2;
    }
  }
  if (iterations <= 0) iterations = 1;
  const auto give_up = Clock::now() + std::chrono::seconds(60);

  char tmpl[] = "/tmp/bridge-bench-XXXXXX";
  if (mkdtemp(tmpl) == nullptr) {
    std::perror("mkdtemp");
    return 1;
  }
  const std::string dir = tmpl;

  // The simulator, in process, 50x real time so the robot's own actions (walks
  // take seconds) do not dominate the wait for an idle robot.
  aibo::sim::SimControlOptions sim_options;
  sim_options.speed = kSimSpeed;
  aibo::sim::SimControl sim(aibo::sim::WorldOptions{}, sim_options);
  aibo::sim::RcodeServerOptions so;
  so.port = 0;
  aibo::StatusOr<std::unique_ptr<aibo::sim::RcodeServer>> server =
      aibo::sim::RcodeServer::Start(&sim, so);
  if (!server.ok()) {
    std::fprintf(stderr, "rcode server: %s\n", server.status().ToString().c_str());
    return 1;
  }
  const int robot_port = (*server)->port();

  int rc = 1;
  std::unique_ptr<aibo::ChildProcess> aibod = aibo::bench::Spawn(
      AIBOD_BIN, {"--config", AIBOD_CONFIG, "--log-level", "warn", "--state-dir",
                  dir + "/state", "--listen", "127.0.0.1:0", "--port-file", dir + "/port",
                  "--metrics-listen", "off"});
  std::unique_ptr<aibo::ChildProcess> bridge;
  std::vector<double> ms;
  int missed = 0;
  do {
    const int aibod_port = aibo::bench::WaitForPortFile(
        dir + "/port", aibod.get(),
        std::chrono::duration_cast<std::chrono::milliseconds>(give_up - Clock::now()));
    if (aibod_port <= 0) {
      std::fprintf(stderr, "aibod did not start\n");
      break;
    }
    const std::string aibod_addr = "127.0.0.1:" + std::to_string(aibod_port);
    bridge = aibo::bench::Spawn(
        RCODE_BRIDGE_BIN,
        {"--robot", "127.0.0.1:" + std::to_string(robot_port), "--aibod", aibod_addr,
         "--actions", ACTIONS_FILE, "--frame-rate", "50"});

    // Online mode needs the robot linked; retry until the bridge is up.
    auto control = aibo::v1::Control::NewStub(
        grpc::CreateChannel(aibod_addr, grpc::InsecureChannelCredentials()));
    bool online = false;
    std::string last_error;
    while (!online && Clock::now() < give_up) {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
      aibo::v1::SetModeRequest req;
      req.set_mode("online");
      aibo::v1::ModeReply reply;
      const grpc::Status s = control->SetMode(&ctx, req, &reply);
      if (s.ok()) {
        online = true;
      } else {
        last_error = s.error_message();
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    }
    if (!online) {
      std::fprintf(stderr, "could not set online mode: %s\n", last_error.c_str());
      break;
    }

    bool ball = sim.GetGroundTruth().ok() && sim.GetGroundTruth()->ball_present;
    for (int i = 0; i < iterations && Clock::now() < give_up; ++i) {
      // Start from an idle robot so the next command is a new one.
      Seen before = Look(sim);
      while ((before.running || before.pending > 0) && Clock::now() < give_up) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        before = Look(sim);
      }
      // Change the world: the ball in view at its start place, or gone.
      const aibo::Status s = ball ? sim.RemoveBall() : sim.PlaceBall({1100.0, 1150.0});
      ball = !ball;
      const Clock::time_point t0 = Clock::now();
      if (!s.ok()) {
        std::fprintf(stderr, "world change failed: %s\n", s.ToString().c_str());
        break;
      }
      const Clock::time_point limit = std::min(give_up, t0 + std::chrono::seconds(5));
      bool arrived = false;
      while (Clock::now() < limit) {
        const Seen now = Look(sim);
        if (now.running || now.pending > 0 || now.songs != before.songs) {
          arrived = true;
          break;
        }
      }
      const Clock::time_point t1 = Clock::now();
      if (!arrived) {
        ++missed;
        continue;
      }
      ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    }
    rc = ms.empty() ? 1 : 0;
  } while (false);

  if (bridge) bridge->Stop();
  if (aibod) aibod->Stop();
  (*server)->Stop();
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);

  std::printf(
      "bridge_bench: loop latency = world change in the in-process simulator (ball "
      "placed/"
      "removed) -> next R-CODE action command arriving at it, via rcode-bridge (50 Hz "
      "frames) and aibod (online); arrival detected by polling SimControl ground truth "
      "(no statement hook); sim at 50x real time. When the bridge is idle-polling, its "
      "frame period (20 ms) "
      "bounds this from below; do_nothing choices send no command and add a loop.\n");
  if (ms.empty()) {
    std::printf("no samples (missed %d)\n", missed);
    return 1;
  }
  std::printf(
      "samples %zu (missed %d)  p50 %.3f ms  p90 %.3f ms  p99 %.3f ms  max %.3f ms\n",
      ms.size(), missed, Percentile(ms, 0.50), Percentile(ms, 0.90), Percentile(ms, 0.99),
      *std::max_element(ms.begin(), ms.end()));
  return rc;
}
