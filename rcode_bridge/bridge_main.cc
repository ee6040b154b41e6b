// rcode-bridge: the robot's side of aibod. Speaks R-CODE to a robot (a real
// ERS-210 or aibo-sim) and RobotLink to aibod; see bridge.h. Logs go to
// stderr; --dry-run prints the R-CODE it would send to stdout instead of
// connecting to a robot. SIGINT/SIGTERM stop it with exit code 0.
// --config FILE takes the settings from a TOML file (bridge_config.h); flags
// given override it.
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <string>
#include <thread>

#include "clients/common/connection_flags.h"
#include "common/stop_signals.h"
#include "rcode_bridge/action_map.h"
#include "rcode_bridge/bridge.h"
#include "rcode_bridge/bridge_config.h"

namespace {

int Fail(const std::string& what) {
  std::fprintf(stderr, "rcode-bridge: %s\n", what.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rcode-bridge: R-CODE robot <-> aibod RobotLink"};
  // What the flags say; a flag given overrides the --config file's value.
  aibo::rcode::BridgeSettings flags;
  std::string config_file;
  bool dry_run = false, verbose = false;
  app.add_option("--config", config_file,
                 "TOML file of these settings, e.g. /etc/aibo-learn/robots/NAME.toml "
                 "(flags override it)");
  app.add_option("--robot", flags.robot, "the robot's R-CODE address HOST:PORT")
      ->capture_default_str();
  // --aibod is the address's old name, kept for scripts.
  aibo::clients::AddConnectionFlags(&app, &flags.aibod, ",--aibod");
  app.add_option("--actions", flags.actions, "the action map (TOML)")
      ->capture_default_str();
  app.add_option("--frame-rate", flags.frame_rate, "idle sensor frames per second")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--action-timeout", flags.action_timeout_ms,
                 "upper bound for one action, ms (aibod's shorter timeout wins)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--wait-poll", flags.wait_poll_ms,
                 "how often a running action's Wait is read, ms (a simulator in "
                 "lockstep finishes an action at the first read after its release)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--dry-run", dry_run, "print the R-CODE instead of connecting to a robot");
  app.add_flag("-v,--verbose", verbose, "debug logging");
  // Block the stop signals before any thread starts (gRPC starts its own when
  // the channel is created), so only sigwait sees them.
  const sigset_t stop_signals = aibo::BlockStopSignals();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  aibo::rcode::BridgeSettings settings;
  if (!config_file.empty()) {
    const aibo::Status loaded = aibo::rcode::LoadBridgeConfig(config_file, &settings);
    if (!loaded.ok()) return Fail(loaded.ToString());
  }
  if (app.count("--robot")) settings.robot = flags.robot;
  if (app.count("--actions")) settings.actions = flags.actions;
  if (app.count("--frame-rate")) settings.frame_rate = flags.frame_rate;
  if (app.count("--action-timeout")) settings.action_timeout_ms = flags.action_timeout_ms;
  if (app.count("--wait-poll")) settings.wait_poll_ms = flags.wait_poll_ms;
  settings.aibod = aibo::rcode::OverrideConnection(settings.aibod, flags.aibod);

  auto logger = spdlog::stderr_color_mt("rcode-bridge");
  spdlog::set_default_logger(logger);
  spdlog::set_level(verbose ? spdlog::level::debug : spdlog::level::info);

  aibo::rcode::BridgeOptions options;
  const aibo::Status robot = aibo::rcode::ParseHostPort(
      settings.robot, &options.robot.host, &options.robot.port);
  if (!robot.ok()) return Fail("--robot: " + robot.message());
  aibo::StatusOr<aibo::clients::Connection> aibod =
      aibo::clients::OpenConnection(settings.aibod);
  if (!aibod.ok()) return Fail(aibod.status().message());
  options.aibod = *std::move(aibod);
  options.frame_rate = settings.frame_rate;
  options.action_timeout = std::chrono::milliseconds(settings.action_timeout_ms);
  options.robot.wait_poll_interval = std::chrono::milliseconds(settings.wait_poll_ms);
  options.dry_run = dry_run;
  options.dry_run_out = &std::cout;

  aibo::StatusOr<aibo::rcode::ActionMap> map =
      aibo::rcode::LoadActionMap(settings.actions);
  if (!map.ok()) return Fail(map.status().ToString());
  const std::string aibod_address = options.aibod.address();
  const std::string aibod_source = options.aibod.options().addr_source;
  auto bridge = aibo::rcode::Bridge::Create(std::move(options), std::move(*map));
  if (!bridge.ok()) return Fail(bridge.status().ToString());

  aibo::rcode::Bridge* b = bridge->get();
  std::thread watcher([&stop_signals, b] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    spdlog::info("signal {}: stopping", sig);
    b->Shutdown();
  });

  spdlog::info("robot {}{}, aibod {} ({}), {} frames/s, actions {}", settings.robot,
               dry_run ? " (dry run)" : "", aibod_address, aibod_source,
               settings.frame_rate, settings.actions);
  const aibo::Status s = b->Run();
  watcher.join();
  const aibo::rcode::BridgeStats st = b->stats();
  spdlog::info("stopped: {} frames, {} actions done, {} failed, robot lost {} times",
               st.frames_sent, st.actions_done, st.actions_failed, st.robot_lost);
  if (!s.ok()) return Fail(s.ToString());
  return 0;
}
