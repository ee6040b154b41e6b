// aibo-sim: a simulated AIBO ERS-210 in the thesis's dog yard, serving R-CODE
// on a loopback TCP port. Prints "aibo-sim listening on 127.0.0.1:PORT" on
// stdout once it accepts clients; logs go to stderr. SIGINT/SIGTERM stop it
// with exit status 0.
//
// With --control-listen HOST:PORT it also serves the gRPC SimWorld control
// service (and grpc.health.v1) there, and prints "aibo-sim control on
// HOST:PORT" with the bound port after the R-CODE line. Off by default: the
// control interface has no authentication, so only loopback hosts are accepted.
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/stop_signals.h"
#include "rcode_bridge/sim/rcode_server.h"
#include "rcode_bridge/sim/sim_config.h"
#include "rcode_bridge/sim/sim_control.h"
#include "rcode_bridge/sim/sim_world_server.h"

namespace {

using aibo::Status;
using aibo::sim::ScriptedEvent;

int Fail(const Status& s) {
  std::fprintf(stderr, "aibo-sim: %s\n", s.ToString().c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"aibo-sim: a simulated AIBO ERS-210 speaking R-CODE over TCP"};
  std::string config_file, speed_text, ball_text, bind = "127.0.0.1", control_listen;
  int port = aibo::sim::kDefaultRcodePort;
  uint64_t seed = 1;
  double width = 0, depth = 0, noise = 1.0;
  int start_hour = 14;
  bool no_ball = false, busy_lab = false, verbose = false;
  std::vector<std::string> say_at, pat_at, hit_at, back_at, ball_at;
  app.add_option("--config", config_file, "TOML configuration file (flags override it)");
  app.add_option("--port", port, "R-CODE TCP port; 0 picks a free one")
      ->check(CLI::Range(0, 65535));
  app.add_option("--bind", bind, "bind address (127.0.0.1 only)");
  app.add_option("--seed", seed, "random seed: the same seed gives the same run");
  app.add_option("--speed", speed_text, "simulated seconds per real second, or 'max'");
  app.add_option("--yard-width", width, "yard width in mm (between the side walls)");
  app.add_option("--yard-depth", depth, "yard depth in mm (open side to back wall)");
  app.add_option("--ball", ball_text, "ball position x,y in mm");
  app.add_flag("--no-ball", no_ball, "no ball in the yard");
  app.add_option("--noise", noise, "noise scale: 0 exact, 1 default")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--start-hour", start_hour, "the Hour clock at simulated time 0")
      ->check(CLI::Range(0, 23));
  app.add_flag("--busy-lab", busy_lab, "people move the ball and talk now and then");
  app.add_option("--say-at", say_at, "T:ID  say voice ID at simulated second T");
  app.add_option("--pat-at", pat_at, "T  pat the head at simulated second T");
  app.add_option("--hit-at", hit_at, "T  hit the head at simulated second T");
  app.add_option("--back-at", back_at, "T  press the back at simulated second T");
  app.add_option("--ball-at", ball_at, "T:X,Y  move the ball at simulated second T");
  app.add_option("--control-listen", control_listen,
                 "serve the gRPC SimWorld control service on HOST:PORT (loopback only; "
                 "port 0 picks a free one); off unless given");
  size_t max_variables = 0, max_queued_actions = 0;
  app.add_option("--max-variables", max_variables,
                 "user variables SET may create (default 1000); more is an ERROR line")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-queued-actions", max_queued_actions,
                 "actions queued behind the running one (default 64); more is an "
                 "ERROR line")
      ->check(CLI::PositiveNumber);
  size_t reply_buffer_kib = 0;
  double idle_timeout_s = 0;
  app.add_option("--reply-buffer-kib", reply_buffer_kib,
                 "replies held for a client that is not reading them, in KiB (default "
                 "256); past it the client's lines wait")
      ->check(CLI::Range(size_t{1}, size_t{1} << 30));
  app.add_option("--idle-timeout", idle_timeout_s,
                 "seconds without a line (or with replies unread) before a client is "
                 "closed (default 60; 0 = never)")
      ->check(CLI::Range(0.0, 1e6));
  app.add_flag("-v,--verbose", verbose, "log every connection event");
  CLI11_PARSE(app, argc, argv);

  auto logger = spdlog::stderr_color_mt("aibo-sim");
  spdlog::set_default_logger(logger);
  spdlog::set_level(verbose ? spdlog::level::debug : spdlog::level::info);

  aibo::sim::SimConfig config;
  if (!config_file.empty()) {
    const Status s = aibo::sim::LoadTomlConfig(config_file, &config);
    if (!s.ok()) return Fail(s);
  }
  if (app.count("--seed")) config.world.seed = seed;
  if (app.count("--port")) config.server.port = static_cast<uint16_t>(port);
  if (app.count("--bind")) config.server.bind_address = bind;
  if (app.count("--speed")) {
    const auto speed = aibo::sim::ParseSpeed(speed_text);
    if (!speed.ok()) return Fail(speed.status());
    config.speed = *speed;
  }
  if (app.count("--yard-width")) config.world.yard.width_mm = width;
  if (app.count("--yard-depth")) config.world.yard.depth_mm = depth;
  if (config.world.yard.width_mm <= 0 || config.world.yard.depth_mm <= 0) {
    return Fail(aibo::InvalidArgumentError("yard width and depth must be > 0"));
  }
  if (app.count("--ball")) {
    const auto p = aibo::sim::ParsePoint(ball_text);
    if (!p.ok()) return Fail(p.status());
    config.world.ball = *p;
  }
  if (no_ball) config.world.ball.reset();
  if (app.count("--noise")) config.noise_scale = noise;
  config.world.noise = aibo::sim::NoiseOptions{}.Scaled(config.noise_scale);
  if (busy_lab) config.world.busy_lab.enabled = true;
  if (app.count("--reply-buffer-kib"))
    config.server.max_unsent_reply_bytes = reply_buffer_kib * 1024;
  if (app.count("--idle-timeout")) {
    config.server.idle_timeout =
        std::chrono::milliseconds(std::llround(idle_timeout_s * 1000.0));
  }
  if (app.count("--max-variables"))
    config.server.interpreter.max_user_variables = max_variables;
  if (app.count("--max-queued-actions"))
    config.world.max_queued_actions = max_queued_actions;
  if (app.count("--start-hour")) config.world.clock_start_s = int64_t{start_hour} * 3600;
  const std::pair<const std::vector<std::string>*, ScriptedEvent::Kind> scripted[] = {
      {&say_at, ScriptedEvent::Kind::kSay},
      {&pat_at, ScriptedEvent::Kind::kPatHead},
      {&hit_at, ScriptedEvent::Kind::kHitHead},
      {&back_at, ScriptedEvent::Kind::kPressBack},
      {&ball_at, ScriptedEvent::Kind::kPlaceBall},
  };
  for (const auto& [values, kind] : scripted) {
    for (const std::string& v : *values) {
      const auto e = aibo::sim::ParseScriptedEvent(kind, v);
      if (!e.ok()) return Fail(e.status());
      config.script.push_back(*e);
    }
  }

  std::optional<aibo::sim::ControlListen> control_address;
  if (app.count("--control-listen")) {
    auto listen = aibo::sim::ParseControlListen(control_listen);
    if (!listen.ok()) return Fail(listen.status());
    control_address = *listen;
  }

  // Block the stop signals before any thread starts, so only sigwait sees them.
  const sigset_t stop_signals = aibo::BlockStopSignals();

  aibo::sim::SimControlOptions control_options;
  control_options.speed = config.speed;
  aibo::sim::SimControl control(config.world, control_options);
  control.WithWorld([&](aibo::sim::World& w) {
    for (const ScriptedEvent& e : config.script) w.Schedule(e);
  });
  auto server = aibo::sim::RcodeServer::Start(&control, config.server);
  if (!server.ok()) return Fail(server.status());

  std::unique_ptr<aibo::sim::SimWorldServer> control_server;
  if (control_address) {
    auto started = aibo::sim::SimWorldServer::Start(&control, *control_address);
    if (!started.ok()) return Fail(started.status());
    control_server = std::move(*started);
  }

  std::cout << "aibo-sim listening on 127.0.0.1:" << (*server)->port() << std::endl;
  if (control_server) {
    std::cout << "aibo-sim control on " << control_server->address() << std::endl;
  }
  spdlog::info("seed {}, speed {}, yard {} x {} mm, ball {}, noise x{}, busy lab {}",
               config.world.seed,
               config.speed == 0 ? std::string("max") : std::to_string(config.speed),
               config.world.yard.width_mm, config.world.yard.depth_mm,
               config.world.ball ? "present" : "none", config.noise_scale,
               config.world.busy_lab.enabled ? "on" : "off");

  int signal = 0;
  sigwait(&stop_signals, &signal);
  spdlog::info("signal {}: stopping", signal);
  if (control_server) control_server->Stop();
  (*server)->Stop();
  return 0;
}
