// soak: minutes of a busy lab through the real aibod, rcode-bridge and
// aibo-sim on loopback, and whether memory, descriptors, latency and the
// person's commands hold up over them (docs/BENCHMARKS.md).
//
// First an idle phase: the robot acting in combined mode at --frame-rate and a
// teleop client at --teleop-hz, with one measuring Events subscriber and no
// dreams. Then the soak: the same plus --subscribers Events subscribers (every
// --slow-every'th reads 10 events a second, as a stalled browser tab does), and
// every --active-s a dream: the teleop client lets its commands finish, aibod
// goes offline, dreams, and comes back to combined, as aiboctl does it.
//
// Targets (exit 1 when one is missed, 2 on bad usage or when the processes do
// not start): no teleop command lost, VmRSS of each process at the end within
// 5% of the soak's start (the first sample after the first dream), p99 frame ->
// command in aibod within 2x the idle phase's, every gap in a subscriber's event
// sequence reported as dropped, a dream installed, the processes alive and
// exiting 0. --no-timing-targets leaves out the RSS and p99 targets (the
// smoke test: a 20 s soak on a loaded machine cannot judge them).
//
// Its pieces (bench/soak/): options, the processes it starts and the
// Control calls it makes, the measuring subscriber (latency_probe), the
// dashboards (subscriber), the person (teleop_person), the /proc sampler and
// the report.
//
// Usage: soak [--minutes 10] [--idle-s 60] [--active-s 40] [--subscribers 50]
//             [--slow-every 10] [--teleop-hz 50] [--frame-rate 30]
//             [--sim-speed 10] [--sample-s 5] [--lease-ms 2000]
//             [--action-timeout-ms 5000] [--memory-length M]
//             [--no-dreams] [--no-timing-targets] [--keep]
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bench/bench_process.h"
#include "bench/soak/control.h"
#include "bench/soak/latency_probe.h"
#include "bench/soak/options.h"
#include "bench/soak/processes.h"
#include "bench/soak/report.h"
#include "bench/soak/sampler.h"
#include "bench/soak/soak_common.h"
#include "bench/soak/subscriber.h"
#include "bench/soak/teleop_person.h"

namespace aibo::soak {
namespace {

// Set by SIGINT or SIGTERM: the soak ends early and reports what it has.
std::atomic<bool> g_interrupted{false};
void OnSignal(int) { g_interrupted.store(true); }

// The children's pids, for the terminate handler: the ChildProcess
// destructors stop them on every other way out.
std::vector<pid_t> g_children;
void KillChildren() {
  for (pid_t p : g_children) kill(p, SIGKILL);
  std::abort();
}

}  // namespace

int Run(int argc, char** argv) {
  const std::optional<Options> parsed = ParseArgs(argc, argv);
  if (!parsed) return 2;
  const Options& o = *parsed;
  struct sigaction sa = {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::set_terminate(KillChildren);
  char tmpl[] = "/tmp/aibo-soak-XXXXXX";
  if (mkdtemp(tmpl) == nullptr) {
    std::perror("mkdtemp");
    return 2;
  }
  const std::string dir = tmpl;
  const std::string load_before = LoadAverage();

  std::unique_ptr<ChildProcess> sim = Start(
      AIBO_SIM_BIN,
      Logged(dir, "aibo-sim", {"--port", "0", "--speed", o.sim_speed, "--seed", "1"}));
  if (sim) g_children.push_back(sim->pid());
  const std::string robot = WaitForListening(dir + "/aibo-sim.out", sim.get());
  std::string config = AIBOD_CONFIG;
  if (o.memory_length >= 0) {
    config = dir + "/aibod.toml";
    if (!WriteConfig(AIBOD_CONFIG, config, o.memory_length)) return 2;
  }
  std::unique_ptr<ChildProcess> aibod = Start(
      AIBOD_BIN,
      Logged(dir, "aibod",
             {"--config", config, "--log-level", "warn", "--state-dir", dir + "/state",
              "--listen", "127.0.0.1:0", "--port-file", dir + "/port", "--metrics-listen",
              "off", "--lease-timeout-ms", std::to_string(o.lease_ms),
              "--action-timeout-ms", std::to_string(o.action_timeout_ms)}));
  if (aibod) g_children.push_back(aibod->pid());
  const int port =
      bench::WaitForPortFile(dir + "/port", aibod.get(), std::chrono::seconds(30));
  if (robot.empty() || port <= 0) {
    std::fprintf(stderr, "soak: %s did not start (logs in %s)\n",
                 robot.empty() ? "aibo-sim" : "aibod", dir.c_str());
    return 2;
  }
  const std::string address = "127.0.0.1:" + std::to_string(port);
  std::unique_ptr<ChildProcess> bridge =
      Start(RCODE_BRIDGE_BIN,
            Logged(dir, "rcode-bridge",
                   {"--robot", robot, "--aibod", address, "--actions", ACTIONS_FILE,
                    "--frame-rate", std::to_string(o.frame_rate)}));
  if (bridge == nullptr) return 2;
  g_children.push_back(bridge->pid());
  std::vector<ChildProcess*> procs = {aibod.get(), bridge.get(), sim.get()};
  SoakOutcome r;
  r.dir = dir;
  r.names = {"aibod", "rcode-bridge", "aibo-sim"};
  auto all_running = [&] {
    for (ChildProcess* p : procs)
      if (!p->Running()) return false;
    return true;
  };

  auto control = v1::Control::NewStub(OwnChannel(address));
  grpc::Status online;
  for (auto until = Clock::now() + std::chrono::seconds(30); Clock::now() < until;) {
    online = SetMode(control.get(), "combined");
    if (online.ok()) break;
    std::this_thread::sleep_for(milliseconds(100));
  }
  if (!online.ok()) {
    std::fprintf(stderr, "soak: combined mode refused: %s (logs in %s)\n",
                 online.error_message().c_str(), dir.c_str());
    return 2;
  }

  std::printf(
      "soak: %.1f min after a %.0f s idle phase; %d Events subscribers (every %dth "
      "slow), teleop %.0f Hz, rcode-bridge --frame-rate %d, aibo-sim --speed %s, a "
      "dream every %.0f s; load average before: %s\n",
      o.minutes, o.idle_s, o.subscribers, o.slow_every, o.teleop_hz, o.frame_rate,
      o.sim_speed.c_str(), o.active_s, load_before.c_str());
  std::fflush(stdout);

  Sampler sampler({aibod->pid(), bridge->pid(), sim->pid()}, o.sample_s);
  LatencyProbe probe(OwnChannel(address));
  Teleop teleop(OwnChannel(address), o.teleop_hz,
                milliseconds(o.action_timeout_ms + 5000));
  r.failed_early = !teleop.WaitAccepted(std::chrono::seconds(10));
  if (r.failed_early) std::fprintf(stderr, "soak: the teleop lease was not granted\n");

  // Sleeps `s` seconds; false when a process died or a signal came first.
  auto hold = [&](double s) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(s));
    while (Clock::now() < until && all_running() && !g_interrupted.load())
      std::this_thread::sleep_for(milliseconds(200));
    return all_running() && !g_interrupted.load();
  };

  // The idle phase.
  r.idle_mark = sampler.Mark("idle");
  probe.SetPhase(0);
  teleop.Resume();
  if (!r.failed_early) r.failed_early = !hold(o.idle_s);
  probe.SetPhase(-1);

  // The soak.
  std::vector<std::unique_ptr<Subscriber>> subscribers;
  for (int i = 0; i < o.subscribers && !r.failed_early; ++i) {
    subscribers.push_back(std::make_unique<Subscriber>(
        address, o.slow_every > 0 && i % o.slow_every == o.slow_every - 1));
  }
  r.start_mark = sampler.Mark("soak begins");
  const auto soak_end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(o.minutes * 60));
  const double active_s = std::min(o.active_s, std::max(1.0, o.minutes * 30));
  r.learner_start = LearnerStatus(control.get());
  auto last_progress = Clock::now();
  while (!r.failed_early && !g_interrupted.load() && Clock::now() < soak_end) {
    probe.SetPhase(1);
    teleop.Resume();
    const double left = std::chrono::duration<double>(soak_end - Clock::now()).count();
    if (!hold(std::min(active_s, std::max(0.0, left)))) break;
    if (!o.dreams) continue;
    probe.SetPhase(-1);
    teleop.Settle(std::chrono::seconds(30));
    grpc::Status s = SetMode(control.get(), "offline");
    if (s.ok()) {
      bool installed = false;
      const std::string what = Dream(control.get(), &installed);
      ++r.dreams;
      if (installed) {
        if (++r.dreams_installed == 1) {
          r.start_mark = sampler.Mark("after the first dream");
          r.learner_start = LearnerStatus(control.get());
        }
      } else if (r.dream_problems.size() < 3) {
        r.dream_problems.push_back(what);
      }
      s = SetMode(control.get(), "combined");
    }
    if (!s.ok()) {
      r.mode_problem = s.error_message();
      break;
    }
    if (Clock::now() - last_progress >= std::chrono::seconds(60)) {
      last_progress = Clock::now();
      const size_t mark = sampler.Mark("progress");
      const Sampler::Sample now = sampler.samples()[mark];
      const Teleop::Stats t = teleop.stats();
      std::printf(
          "%5.0f s: VmRSS aibod %.1f, rcode-bridge %.1f, aibo-sim %.1f MiB; "
          "%llu commands executed, %llu lost; %d dreams; load %s\n",
          now.t_s, Mib(now.rss_kib[0]), Mib(now.rss_kib[1]), Mib(now.rss_kib[2]),
          (unsigned long long)t.executed, (unsigned long long)t.lost, r.dreams,
          LoadAverage().c_str());
      std::fflush(stdout);
    }
  }
  probe.SetPhase(-1);
  teleop.Settle(std::chrono::seconds(30));
  r.end_mark = sampler.Mark("soak ends");
  r.learner_end = LearnerStatus(control.get());
  r.alive = all_running();
  for (auto& sub : subscribers) {
    sub->Stop();
    r.subscribers.push_back(sub->figures());
  }
  subscribers.clear();  // their connections close too, as closed tabs' do
  std::this_thread::sleep_for(std::chrono::seconds(3));
  r.after_mark = sampler.Mark("3 s after the subscribers left");
  probe.Stop();
  teleop.Stop();
  sampler.Stop();
  r.load_after = LoadAverage();
  for (ChildProcess* p : {bridge.get(), aibod.get(), sim.get()})
    r.exit_codes.push_back(p->Stop(std::chrono::seconds(10)));

  r.samples = sampler.samples();
  r.idle = probe.Take(0);
  r.soak = probe.Take(1);
  r.faults = probe.Faults();
  r.teleop = teleop.stats();
  r.interrupted = g_interrupted.load();
  const bool ok = Report(o, r);
  if (o.keep || !ok) {
    std::printf("logs and store kept in %s\n", dir.c_str());
  } else {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  return ok ? 0 : 1;
}

}  // namespace aibo::soak

int main(int argc, char** argv) { return aibo::soak::Run(argc, argv); }
