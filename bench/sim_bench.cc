// How many simulated steps per second aibo-sim sustains at max speed.
//
// A step is what the bridge does per learning step: queue one of the thesis's
// actions, wait for it (GET:Wait), read five sensors (one PRINT). An episode
// is 30 steps, then the yard is reset. Target: 500 episodes of 30 steps in
// under 2 minutes, i.e. at least 125 steps/s end to end; the TCP loop should
// manage thousands.
//
//   sim_bench                      # all benchmarks
//   sim_bench --benchmark_filter=Tcp
#include <benchmark/benchmark.h>
#include <spdlog/spdlog.h>

#include <array>
#include <boost/asio.hpp>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "rcode_bridge/rcode_reader.h"
#include "rcode_bridge/sim/rcode_interpreter.h"
#include "rcode_bridge/sim/rcode_server.h"
#include "rcode_bridge/sim/sim_control.h"
#include "rcode_bridge/sim/world.h"

namespace {

using aibo::sim::Action;
using aibo::sim::Sensor;

constexpr int kStepsPerEpisode = 30;

// The learning test's 13 actions, as R-CODE and as world actions.
const std::array<std::string_view, 13> kActionLines = {
    "PLAY:ACTION:WALK:0:100",     "PLAY:ACTION:WALK:180:100",
    "PLAY:ACTION:WALK:45:100",    "PLAY:ACTION:WALK:-45:100",
    "PLAY:ACTION:TURN:30",        "PLAY:ACTION:TURN:-30",
    "PLAY:ACTION:MOVE_HEAD:0:20", "PLAY:ACTION:MOVE_HEAD:0:-20",
    "PLAY:ACTION:MOVE_HEAD:40:0", "PLAY:ACTION:MOVE_HEAD:-40:0",
    "PLAY:ACTION:MOVE_HEAD:0:0",  "PLAY:ACTION:SEARCH:PINK_BALL",
    "PLAY:ACTION:STAND",
};
const std::array<Action, 13> kActions = {
    Action::Walk(0, 100),     Action::Walk(180, 100),   Action::Walk(45, 100),
    Action::Walk(-45, 100),   Action::Turn(30),         Action::Turn(-30),
    Action::MoveHead(0, 20),  Action::MoveHead(0, -20), Action::MoveHead(40, 0),
    Action::MoveHead(-40, 0), Action::MoveHead(0, 0),   Action::SearchPinkBall(),
    Action::Stand(),
};
constexpr std::string_view kPrintLine =
    "PRINT:\"%d %d %d %d %d\":Distance:Pink_Ball:Pink_Ball_D:Pink_Ball_H:Pink_Ball_V";

void BM_WorldStep(benchmark::State& state) {
  aibo::sim::WorldOptions o;
  o.busy_lab.enabled = true;
  aibo::sim::World world(o);
  uint64_t step = 0;
  for (auto _ : state) {
    if (step % kStepsPerEpisode == 0) world.ResetYard();
    if (!world.Enqueue(kActions[(step * 7) % kActions.size()]).ok()) {
      state.SkipWithError("enqueue failed");
      break;
    }
    world.RunUntilIdle();
    int sum = world.ReadSensor(Sensor::kWait);
    for (const Sensor s : {Sensor::kDistance, Sensor::kPinkBall, Sensor::kPinkBallD,
                           Sensor::kPinkBallH, Sensor::kPinkBallV}) {
      sum += world.ReadSensor(s);
    }
    benchmark::DoNotOptimize(sum);
    ++step;
  }
  state.SetItemsProcessed(static_cast<int64_t>(step));
  state.counters["sim_s_per_step"] =
      benchmark::Counter(static_cast<double>(world.now_ms()) / 1000.0 /
                         static_cast<double>(step ? step : 1));
}
BENCHMARK(BM_WorldStep);

// The same step through the R-CODE interpreter, without a socket.
void BM_InterpreterStep(benchmark::State& state) {
  aibo::sim::SimControl control(aibo::sim::WorldOptions{},
                                aibo::sim::SimControlOptions{.speed = 0.0});
  aibo::sim::RcodeInterpreter interpreter(&control);
  std::string out;
  uint64_t step = 0;
  for (auto _ : state) {
    if (step % kStepsPerEpisode == 0) {
      if (!control.Reset({.reset_yard = true}).ok()) state.SkipWithError("reset failed");
    }
    out.clear();
    interpreter.HandleLine(kActionLines[(step * 7) % kActionLines.size()], &out);
    interpreter.HandleLine("GET:Wait", &out);
    interpreter.HandleLine(kPrintLine, &out);
    benchmark::DoNotOptimize(out.data());
    ++step;
  }
  state.SetItemsProcessed(static_cast<int64_t>(step));
}
BENCHMARK(BM_InterpreterStep);

// A blocking client that sends one line and waits for its reply lines.
class Client {
 public:
  explicit Client(uint16_t port) : socket_(io_) {
    socket_.connect({boost::asio::ip::make_address_v4("127.0.0.1"), port});
    socket_.set_option(boost::asio::ip::tcp::no_delay(true));
    // The banner ends in ACK.
    while (!saw_ack_) ReadSome();
  }

  // Sends line and returns after `lines` lines came back (echo included).
  bool Exchange(std::string_view line, int lines) {
    std::string bytes(line);
    bytes.push_back('\n');
    boost::asio::write(socket_, boost::asio::buffer(bytes));
    while (lines_ < lines) {
      if (!ReadSome()) return false;
    }
    lines_ -= lines;
    return !error_;
  }

 private:
  bool ReadSome() {
    boost::system::error_code ec;
    const size_t n = socket_.read_some(boost::asio::buffer(buf_), ec);
    if (ec) return false;
    events_.clear();
    reader_.Feed(std::string_view(buf_.data(), n), &events_);
    for (const auto& e : events_) {
      if (e.kind == aibo::rcode::EventKind::kControl) saw_ack_ = true;
      if (e.kind == aibo::rcode::EventKind::kLine) ++lines_;
      if (e.kind == aibo::rcode::EventKind::kError) error_ = true;
    }
    return true;
  }

  boost::asio::io_context io_;
  boost::asio::ip::tcp::socket socket_;
  aibo::rcode::LineReader reader_;
  std::vector<aibo::rcode::ReaderEvent> events_;
  std::array<char, 4096> buf_;
  int lines_ = 0;
  bool saw_ack_ = false;
  bool error_ = false;
};

void BM_TcpStep(benchmark::State& state) {
  aibo::sim::WorldOptions o;
  o.busy_lab.enabled = true;
  aibo::sim::SimControl control(o, aibo::sim::SimControlOptions{.speed = 0.0});
  aibo::sim::RcodeServerOptions so;
  so.port = 0;
  auto server = aibo::sim::RcodeServer::Start(&control, so);
  if (!server.ok()) {
    state.SkipWithError(server.status().ToString().c_str());
    return;
  }
  Client client((*server)->port());
  uint64_t step = 0;
  for (auto _ : state) {
    if (step % kStepsPerEpisode == 0 && !control.Reset({.reset_yard = true}).ok()) {
      state.SkipWithError("reset failed");
      break;
    }
    const bool ok = client.Exchange(kActionLines[(step * 7) % kActionLines.size()], 1) &&
                    client.Exchange("GET:Wait", 2) && client.Exchange(kPrintLine, 2);
    if (!ok) {
      state.SkipWithError("R-CODE exchange failed");
      break;
    }
    ++step;
  }
  state.SetItemsProcessed(static_cast<int64_t>(step));
  state.counters["episodes_per_s"] = benchmark::Counter(
      static_cast<double>(step) / kStepsPerEpisode, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TcpStep)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);  // one connect line per run is noise here
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
