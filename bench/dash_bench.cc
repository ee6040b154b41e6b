// dash_bench: how soon an event reaches the dashboard's pages. Starts the real
// aibod and aibo-dash on loopback, opens N WebSocket clients on /ws (what each
// browser tab opens), sends sensor frames on RobotLink at a steady rate and
// measures, for every frame and every client, the time from the frame leaving
// the robot's side to its "frame" message arriving at the client.
//
// Usage: dash_bench [clients=10] [frames=500] [rate_hz=50]
// Prints p50, p95, p99 and max in milliseconds, and messages lost.
#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "aibo/v1/robot_link.grpc.pb.h"
#include "bench/bench_process.h"
#include "common/child_process.h"

namespace v1 = aibo::v1;
namespace beast = boost::beast;
using tcp = boost::asio::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {}  // namespace

int main(int argc, char** argv) {
  const int clients = argc > 1 ? std::atoi(argv[1]) : 10;
  const int frames = argc > 2 ? std::atoi(argv[2]) : 500;
  const double rate = argc > 3 ? std::atof(argv[3]) : 50;
  if (clients < 1 || frames < 1 || !(rate > 0)) {
    std::fprintf(stderr, "usage: dash_bench [clients>=1] [frames>=1] [rate_hz>0]\n");
    return 2;
  }
  char tmpl[] = "/tmp/aibo-dash-bench-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  std::ofstream(dir + "/aibod.toml")
      << "log_level = \"warn\"\n[learner]\nmemory_length = 3\n"
      << "[[learner.sensors]]\nname = \"Pink_Ball\"\nkind = \"integer\"\nmin = 0\nmax = "
         "1\n";
  const std::unique_ptr<aibo::ChildProcess> aibod = aibo::bench::Spawn(
      AIBOD_BIN,
      {"--config", dir + "/aibod.toml", "--listen", "127.0.0.1:0", "--port-file",
       dir + "/port", "--metrics-listen", "", "--state-dir", dir + "/state"});
  const int port = aibo::bench::WaitForPortFile(dir + "/port", aibod.get());
  if (port <= 0) {
    std::fprintf(stderr, "aibod did not start\n");
    return 1;
  }
  const std::string addr = "127.0.0.1:" + std::to_string(port);
  const std::unique_ptr<aibo::ChildProcess> dash = aibo::bench::Spawn(
      AIBO_DASH_BIN,
      {"--listen", "127.0.0.1:0", "--port-file", dir + "/dash_port", "--addr", addr});
  const int dash_port = aibo::bench::WaitForPortFile(dir + "/dash_port", dash.get());
  if (dash_port <= 0) {
    std::fprintf(stderr, "aibo-dash did not start\n");
    aibod->Stop();
    return 1;
  }

  // Frame seq -> when it left, filled before the frame is written.
  std::vector<std::atomic<int64_t>> sent(static_cast<size_t>(frames));
  std::mutex mu;
  std::vector<double> ms;
  std::atomic<int> connected{0};
  std::atomic<uint64_t> received{0}, dropped{0};
  std::atomic<bool> done{false};
  std::vector<std::thread> readers;
  for (int c = 0; c < clients; ++c) {
    readers.emplace_back([&, c] {
      try {
        boost::asio::io_context io;
        tcp::resolver resolver(io);
        beast::websocket::stream<tcp::socket> ws(io);
        boost::asio::connect(ws.next_layer(),
                             resolver.resolve("127.0.0.1", std::to_string(dash_port)));
        ws.handshake("127.0.0.1:" + std::to_string(dash_port), "/ws");
        connected.fetch_add(1);
        std::vector<double> mine;
        beast::flat_buffer buffer;
        while (!done.load()) {
          buffer.clear();
          ws.read(buffer);
          const auto now = Clock::now().time_since_epoch().count();
          nlohmann::json m = nlohmann::json::parse(
              beast::buffers_to_string(buffer.data()), nullptr, false);
          if (m.is_discarded()) continue;
          if (m["type"] == "dropped") dropped.fetch_add(m["data"].value("count", 0));
          if (m["type"] != "frame") continue;
          const nlohmann::json& f = m["data"]["frame"];
          if (!f.contains("seq")) continue;
          const long long seq = std::atoll(f["seq"].get<std::string>().c_str());
          if (seq < 1 || seq > frames) continue;
          const int64_t t0 = sent[static_cast<size_t>(seq - 1)].load();
          if (t0 == 0) continue;
          received.fetch_add(1);
          mine.push_back(
              std::chrono::duration<double, std::milli>(Clock::duration(now - t0))
                  .count());
          if (seq == frames) break;
        }
        std::lock_guard<std::mutex> lock(mu);
        ms.insert(ms.end(), mine.begin(), mine.end());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "client %d: %s\n", c, e.what());
      }
    });
  }
  while (connected.load() < clients)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // snapshots sent

  auto channel = grpc::CreateChannel(addr, grpc::InsecureChannelCredentials());
  grpc::ClientContext robot_ctx;
  auto robot = v1::RobotLink::NewStub(channel)->Connect(&robot_ctx);
  v1::BridgeMessage frame;
  auto* ball = frame.mutable_frame()->add_values();
  ball->set_name("Pink_Ball");
  const auto period = std::chrono::duration<double>(1.0 / rate);
  const auto start = Clock::now();
  for (int i = 1; i <= frames; ++i) {
    std::this_thread::sleep_until(
        start + std::chrono::duration_cast<Clock::duration>(period * (i - 1)));
    ball->set_raw(i % 2);
    frame.mutable_frame()->set_seq(static_cast<uint64_t>(i));
    sent[static_cast<size_t>(i - 1)].store(Clock::now().time_since_epoch().count());
    if (!robot->Write(frame)) {
      std::fprintf(stderr, "robot link closed\n");
      break;
    }
  }
  std::this_thread::sleep_for(std::chrono::seconds(2));
  done = true;
  dash->Signal(SIGTERM);  // ends the clients' reads
  for (std::thread& t : readers) t.join();
  robot->WritesDone();
  robot_ctx.TryCancel();
  aibod->Signal(SIGTERM);
  dash->Wait();
  aibod->Wait();

  if (ms.empty()) {
    std::fprintf(stderr, "no frame reached a client\n");
    return 1;
  }
  std::sort(ms.begin(), ms.end());
  auto pct = [&](double p) { return ms[static_cast<size_t>(p * (ms.size() - 1))]; };
  const uint64_t expected =
      static_cast<uint64_t>(clients) * static_cast<uint64_t>(frames);
  std::printf(
      "frame on RobotLink -> its message on /ws: %d clients, %d frames at %.0f Hz\n",
      clients, frames, rate);
  std::printf("p50 %.2f ms  p95 %.2f ms  p99 %.2f ms  max %.2f ms\n", pct(0.5), pct(0.95),
              pct(0.99), ms.back());
  std::printf("received %llu of %llu, %llu reported dropped\n",
              static_cast<unsigned long long>(received.load()),
              static_cast<unsigned long long>(expected),
              static_cast<unsigned long long>(dropped.load()));
  return 0;
}
