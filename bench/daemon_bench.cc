// daemon_bench: round-trip latency from a sensor frame sent on RobotLink to the
// action command coming back, against the real aibod, in online mode with one
// Events subscriber attached (reading every event, frames too), over each
// transport a client may use: aibod's Unix socket, plain loopback TCP, and TLS
// on loopback (a self-signed certificate made with the openssl command line).
//
// Usage: daemon_bench [iterations] [--transport unix|tcp|tls]
//   (default: all three, one after the other, each against a fresh aibod;
//   prints p50, p90, p99, max in microseconds for each)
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
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "aibo/v1/robot_link.grpc.pb.h"
#include "bench/bench_process.h"
#include "common/child_process.h"

namespace v1 = aibo::v1;

namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// One run against a fresh aibod over `transport`; 0 when it ran.
int Run(const std::string& transport, int iterations) {
  char tmpl[] = "/tmp/aibod-bench-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  std::string config = aibo::bench::WriteTwoSensorConfig(dir);
  if (transport == "tls") {
    const std::string make =
        "openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes "
        "-keyout " +
        dir + "/key.pem -out " + dir +
        "/cert.pem -days 1 "
        "-subj /CN=localhost -addext subjectAltName=IP:127.0.0.1 2>/dev/null";
    if (std::system(make.c_str()) != 0) {
      std::fprintf(stderr,
                   "tls: the openssl command line could not make a certificate\n");
      return 1;
    }
    std::ofstream(config, std::ios::app)
        << "[security]\ntls_cert = \"" << dir << "/cert.pem\"\ntls_key = \"" << dir
        << "/key.pem\"\n";
  }
  int port = 0;
  const std::unique_ptr<aibo::ChildProcess> aibod =
      aibo::bench::StartAibod(AIBOD_BIN, dir, config, &port);
  if (aibod == nullptr) return 1;
  std::shared_ptr<grpc::Channel> channel;
  if (transport == "unix") {
    channel = grpc::CreateChannel("unix:" + dir + "/state/aibod.sock",
                                  grpc::InsecureChannelCredentials());
  } else if (transport == "tls") {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = ReadFile(dir + "/cert.pem");
    channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                  grpc::SslCredentials(ssl));
  } else {
    channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                  grpc::InsecureChannelCredentials());
  }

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
  std::printf(
      "%s: frame -> action command round trip, %d iterations, 1 Events "
      "subscriber\n",
      transport.c_str(), iterations);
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

}  // namespace

int main(int argc, char** argv) {
  int iterations = 20000;
  std::vector<std::string> transports = {"unix", "tcp", "tls"};
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--transport" && i + 1 < argc) {
      const std::string t = argv[++i];
      if (t != "unix" && t != "tcp" && t != "tls") {
        std::fprintf(stderr, "--transport: expected unix, tcp or tls, got '%.64s'\n",
                     t.c_str());
        return 2;
      }
      transports = {t};
    } else {
      iterations = std::atoi(arg.c_str());
      if (iterations <= 0) {
        std::fprintf(stderr,
                     "usage: daemon_bench [iterations] [--transport unix|tcp|tls]\n");
        return 2;
      }
    }
  }
  int failed = 0;
  for (const std::string& t : transports) failed |= Run(t, iterations);
  return failed;
}
