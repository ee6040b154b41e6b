// daemon_bench: round-trip latency from a sensor frame sent on RobotLink to the
// action command coming back, against the real aibod on loopback, in online
// mode with one Events subscriber attached (reading every event, frames too).
//
// Usage: daemon_bench [iterations]   (prints p50, p90, p99, max in microseconds)
#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "aibo/v1/robot_link.grpc.pb.h"
#include "bench/bench_process.h"
#include "common/child_process.h"

namespace v1 = aibo::v1;

int main(int argc, char** argv) {
  const int iterations = argc > 1 ? std::atoi(argv[1]) : 20000;
  char tmpl[] = "/tmp/aibod-bench-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  int port = 0;
  const std::unique_ptr<aibo::ChildProcess> aibod = aibo::bench::StartAibod(
      AIBOD_BIN, dir, aibo::bench::WriteTwoSensorConfig(dir), &port);
  if (aibod == nullptr) return 1;
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                     grpc::InsecureChannelCredentials());

  // The dashboard: reads everything as fast as it can.
  grpc::ClientContext events_ctx;
  auto events_stub = v1::Events::NewStub(channel);
  auto events = events_stub->Subscribe(&events_ctx, v1::SubscribeRequest());
  events->WaitForInitialMetadata();
  std::atomic<uint64_t> seen{0}, dropped{0};
  std::thread reader([&] {
    v1::Event e;
    while (events->Read(&e)) {
      seen.fetch_add(1);
      dropped.fetch_add(e.dropped_before());
    }
  });

  grpc::ClientContext robot_ctx;
  auto robot_stub = v1::RobotLink::NewStub(channel);
  auto robot = robot_stub->Connect(&robot_ctx);
  {
    grpc::ClientContext ctx;
    v1::SetModeRequest req;
    req.set_mode("online");
    v1::ModeReply reply;
    // The link attaches asynchronously; retry until online is allowed.
    grpc::Status s;
    for (int i = 0; i < 200; ++i) {
      grpc::ClientContext c;
      s = v1::Control::NewStub(channel)->SetMode(&c, req, &reply);
      if (s.ok()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (!s.ok()) {
      std::fprintf(stderr, "online refused: %s\n", s.error_message().c_str());
      return 1;
    }
  }

  v1::BridgeMessage frame;
  auto* ball = frame.mutable_frame()->add_values();
  ball->set_name("Pink_Ball");
  auto* distance = frame.mutable_frame()->add_values();
  distance->set_name("Distance");
  v1::BridgeMessage finished;
  finished.mutable_finished()->set_ok(true);
  std::vector<double> micros;
  micros.reserve(iterations);
  v1::RobotCommand command;
  for (int i = 0; i < iterations + 100; ++i) {
    ball->set_raw(i % 2);
    distance->set_raw(100 + (i * 37) % 800);
    frame.mutable_frame()->set_seq(i);
    const auto t0 = std::chrono::steady_clock::now();
    robot->Write(frame);
    do {
      if (!robot->Read(&command)) {
        std::fprintf(stderr, "robot link closed\n");
        return 1;
      }
    } while (!command.has_action());
    const auto t1 = std::chrono::steady_clock::now();
    if (i >= 100)
      micros.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    finished.mutable_finished()->set_command_id(command.action().command_id());
    robot->Write(finished);
  }
  std::sort(micros.begin(), micros.end());
  auto pct = [&](double p) {
    return micros[static_cast<size_t>(p * (micros.size() - 1))];
  };
  std::printf("frame -> action command round trip, %d iterations, 1 Events subscriber\n",
              iterations);
  std::printf("p50 %.1f us  p90 %.1f us  p99 %.1f us  max %.1f us\n", pct(0.5), pct(0.9),
              pct(0.99), micros.back());
  std::printf("subscriber saw %llu events, %llu dropped\n",
              static_cast<unsigned long long>(seen.load()),
              static_cast<unsigned long long>(dropped.load()));

  robot->WritesDone();
  robot_ctx.TryCancel();
  events_ctx.TryCancel();
  reader.join();
  aibod->Signal(SIGTERM);
  const int code = aibod->Wait();
  std::filesystem::remove_all(dir);
  return code == 0 ? 0 : 1;
}
