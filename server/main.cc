// aibod: the learner daemon. See server/daemon.h and deploy/aibod.toml.
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <iostream>

#include "common/heap.h"
#include "common/stop_signals.h"
#include "server/daemon.h"
#include "server/daemon_config.h"

int main(int argc, char** argv) {
  // Two arenas, not glibc's sixteen on two cores: freed memory stays in the
  // arena it came from, and with one per gRPC thread the soak's aibod grew by
  // 15% in four minutes, 6% with two (docs/BENCHMARKS.md). Before any thread.
  aibo::BoundHeapArenas(2);
  // The stop and reload signals, blocked before anything starts a thread.
  aibo::BlockStopSignals(aibo::Hangup::kTake);
  CLI::App app{"aibod - the aibo-learn learner daemon"};
  std::string config_path;
  std::string listen, port_file, state_dir, log_level, mode, metrics_listen,
      metrics_port_file;
  std::string token_file, local_socket;
  int lease_timeout_ms = 0, action_timeout_ms = 0;
  int64_t store_max_pages = -1;
  bool print_config = false;
  bool salvage = false;
  app.add_option("--config", config_path, "TOML config file");
  app.add_option("--listen", listen,
                 "gRPC address host:port (port 0 picks one); 'off': no TCP");
  app.add_option("--local-socket", local_socket,
                 "gRPC Unix socket unix:/path; 'off': none");
  app.add_option("--port-file", port_file, "write the bound gRPC port here");
  app.add_option("--state-dir", state_dir, "directory for the store and snapshots");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|critical|off");
  app.add_option("--mode", mode, "mode at start-up");
  app.add_option("--metrics-listen", metrics_listen,
                 "address of /metrics; 'off' disables");
  app.add_option("--metrics-port-file", metrics_port_file,
                 "write the bound metrics port here");
  app.add_option("--token-file", token_file, "bearer tokens with roles");
  app.add_option("--lease-timeout-ms", lease_timeout_ms, "teleop lease timeout");
  app.add_option("--action-timeout-ms", action_timeout_ms, "action command timeout");
  app.add_option("--store-max-pages", store_max_pages,
                 "cap the store at this many database pages (0: no cap)")
      ->check(CLI::Range(int64_t{0}, int64_t{4294967294}));
  app.add_flag("--print-config", print_config, "print the effective config and exit");
  app.add_flag("--salvage", salvage,
               "start from a store with damaged log records: skip them (counted in "
               "store_health) instead of refusing to start");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  // Logs go to stderr, which journald captures; no timestamps of our own.
  auto logger = spdlog::stderr_color_mt("aibod");
  logger->set_pattern("%^%l%$: %v");
  spdlog::set_default_logger(logger);

  // Flags override the file; SIGHUP re-reads the file under the same flags.
  aibo::server::DaemonConfig config = aibo::server::DefaultDaemonConfig();
  if (!config_path.empty()) {
    aibo::Status s = aibo::server::LoadDaemonConfigFile(config_path, &config);
    if (!s.ok()) {
      spdlog::critical("{}", s.ToString());
      return 2;
    }
  }
  auto apply_flags = [&](aibo::server::DaemonConfig* c) {
    if (!listen.empty()) c->listen = listen == "off" ? "" : listen;
    if (!local_socket.empty())
      c->local_socket = local_socket == "off" ? "" : local_socket;
    if (!port_file.empty()) c->port_file = port_file;
    if (!state_dir.empty()) c->state_dir = state_dir;
    if (!log_level.empty()) c->log_level = log_level;
    if (!mode.empty()) c->mode = mode;
    if (!metrics_listen.empty())
      c->metrics_listen = metrics_listen == "off" ? "" : metrics_listen;
    if (!metrics_port_file.empty()) c->metrics_port_file = metrics_port_file;
    if (!token_file.empty()) c->security.token_file = token_file;
    if (lease_timeout_ms > 0) c->lease_timeout_ms = lease_timeout_ms;
    if (action_timeout_ms > 0) c->action_timeout_ms = action_timeout_ms;
    if (store_max_pages >= 0) c->store_max_pages = static_cast<uint64_t>(store_max_pages);
    c->salvage = salvage;
  };
  apply_flags(&config);
  aibo::Status valid = aibo::server::ValidateDaemonConfig(config);
  if (!valid.ok()) {
    spdlog::critical("{}", valid.ToString());
    return 2;
  }
  if (print_config) {
    std::cout << aibo::server::DaemonConfigToToml(config);
    return 0;
  }
  return aibo::server::RunDaemon(config, config_path, apply_flags);
}
