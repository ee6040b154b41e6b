// store_reads_bench: what viewers reading the store cost everyone else.
// Starts the real aibod on loopback with a store, fills the log with `frames`
// robot round trips in online mode, then times `calls` Control.GetStatus
// calls twice: alone, and while `readers` threads loop on Policy.ListEpisodes
// and Control.Export (JSONL) as viewers do. Prints GetStatus p50/p99 for both,
// and the exports' size and p50/p99.
//
// Usage: store_reads_bench [frames=3000] [calls=2000] [readers=8] [aibod=built one]
// (the last argument runs another aibod binary, e.g. an older build, for a
// before/after comparison).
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
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/policy.grpc.pb.h"
#include "aibo/v1/robot_link.grpc.pb.h"
#include "bench/bench_process.h"
#include "common/child_process.h"

namespace v1 = aibo::v1;
using Clock = std::chrono::steady_clock;

namespace {

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(p * static_cast<double>(v.size() - 1))];
}

double Ms(Clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

// `calls` GetStatus round trips, each in ms; empty when one fails.
std::vector<double> TimeGetStatus(v1::Control::Stub* control, int calls) {
  std::vector<double> ms;
  for (int i = 0; i < calls; ++i) {
    grpc::ClientContext ctx;
    v1::StatusReply reply;
    const auto t0 = Clock::now();
    if (!control->GetStatus(&ctx, v1::GetStatusRequest(), &reply).ok()) return {};
    ms.push_back(Ms(Clock::now() - t0));
  }
  return ms;
}

// Fills the log: online mode, `frames` frame -> action -> finished round trips.
bool Fill(const std::shared_ptr<grpc::Channel>& channel, int frames) {
  grpc::ClientContext robot_ctx;
  auto robot_stub = v1::RobotLink::NewStub(channel);
  auto robot = robot_stub->Connect(&robot_ctx);
  grpc::Status s;
  for (int i = 0; i < 400; ++i) {
    grpc::ClientContext c;
    v1::SetModeRequest req;
    req.set_mode("online");
    v1::ModeReply reply;
    s = v1::Control::NewStub(channel)->SetMode(&c, req, &reply);
    if (s.ok()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (!s.ok()) {
    std::fprintf(stderr, "online refused: %s\n", s.error_message().c_str());
    return false;
  }
  v1::BridgeMessage frame;
  auto* ball = frame.mutable_frame()->add_values();
  ball->set_name("Pink_Ball");
  auto* distance = frame.mutable_frame()->add_values();
  distance->set_name("Distance");
  v1::BridgeMessage finished;
  finished.mutable_finished()->set_ok(true);
  v1::RobotCommand command;
  for (int i = 0; i < frames; ++i) {
    ball->set_raw(i % 2);
    distance->set_raw(100 + (i * 37) % 800);
    frame.mutable_frame()->set_seq(i);
    robot->Write(frame);
    do {
      if (!robot->Read(&command)) return false;
    } while (!command.has_action());
    finished.mutable_finished()->set_command_id(command.action().command_id());
    robot->Write(finished);
  }
  {
    grpc::ClientContext c;
    v1::SetModeRequest req;
    req.set_mode("idle");
    v1::ModeReply reply;
    (void)v1::Control::NewStub(channel)->SetMode(&c, req, &reply);
  }
  robot->WritesDone();
  robot_ctx.TryCancel();
  (void)robot->Finish();
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 3000;
  const int calls = argc > 2 ? std::atoi(argv[2]) : 2000;
  const int readers = argc > 3 ? std::atoi(argv[3]) : 8;
  const std::string aibod_bin = argc > 4 ? argv[4] : AIBOD_BIN;
  char tmpl[] = "/tmp/aibod-reads-bench-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  int port = 0;
  const std::unique_ptr<aibo::ChildProcess> aibod = aibo::bench::StartAibod(
      aibod_bin, dir, aibo::bench::WriteTwoSensorConfig(dir), &port);
  if (aibod == nullptr) return 1;
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                     grpc::InsecureChannelCredentials());
  if (!Fill(channel, frames)) {
    std::fprintf(stderr, "filling the log failed\n");
    return 1;
  }
  auto control = v1::Control::NewStub(channel);
  (void)TimeGetStatus(control.get(), 100);  // warm up
  const std::vector<double> alone = TimeGetStatus(control.get(), calls);

  std::atomic<bool> reading{true};
  std::mutex mu;
  std::vector<double> export_ms;
  size_t export_bytes = 0;
  uint64_t failed_reads = 0;
  std::vector<std::thread> threads;
  for (int t = 0; t < readers; ++t) {
    threads.emplace_back([&, t] {
      auto policy = v1::Policy::NewStub(channel);
      auto viewer = v1::Control::NewStub(channel);
      for (int i = 0; reading.load(); ++i) {
        if ((i + t) % 2 == 0) {
          grpc::ClientContext ctx;
          v1::ListEpisodesReply reply;
          if (!policy->ListEpisodes(&ctx, {}, &reply).ok()) {
            std::lock_guard<std::mutex> lock(mu);
            ++failed_reads;
          }
          continue;
        }
        grpc::ClientContext ctx;
        v1::ExportRequest req;
        req.set_format("jsonl");
        const auto t0 = Clock::now();
        auto reader = viewer->Export(&ctx, req);
        v1::ExportChunk chunk;
        size_t bytes = 0;
        while (reader->Read(&chunk)) bytes += chunk.data().size();
        const bool ok = reader->Finish().ok();
        {
          std::lock_guard<std::mutex> lock(mu);
          if (ok) {
            export_ms.push_back(Ms(Clock::now() - t0));
            export_bytes = bytes;
          } else {
            ++failed_reads;  // e.g. RESOURCE_EXHAUSTED: more exports than may run
          }
        }
        // A refused viewer tries again a little later, as aiboctl's user would.
        if (!ok) std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the readers get going
  const std::vector<double> loaded = TimeGetStatus(control.get(), calls);
  reading = false;
  for (std::thread& t : threads) t.join();

  if (alone.empty() || loaded.empty()) {
    std::fprintf(stderr, "a GetStatus call failed\n");
    return 1;
  }
  std::printf("aibod %s, log of %d round trips, export %zu bytes\n", aibod_bin.c_str(),
              frames, export_bytes);
  std::printf("GetStatus alone:             p50 %.2f ms  p99 %.2f ms  (%d calls)\n",
              Percentile(alone, 0.5), Percentile(alone, 0.99), calls);
  std::printf("GetStatus with %d readers:    p50 %.2f ms  p99 %.2f ms\n", readers,
              Percentile(loaded, 0.5), Percentile(loaded, 0.99));
  std::printf(
      "Export meanwhile:            p50 %.1f ms  p99 %.1f ms  (%zu exports, "
      "%llu reads refused or failed)\n",
      Percentile(export_ms, 0.5), Percentile(export_ms, 0.99), export_ms.size(),
      static_cast<unsigned long long>(failed_reads));
  aibod->Signal(SIGTERM);
  const int code = aibod->Wait();
  std::filesystem::remove_all(dir);
  return code == 0 ? 0 : 1;
}
