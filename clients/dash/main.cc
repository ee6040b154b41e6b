// aibo-dash: the web dashboard. Serves the page on loopback and relays aibod's
// events to every open tab. See clients/dash/README.md.
#include <signal.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

#include "clients/common/connection_flags.h"
#include "clients/dash/aibod_link.h"
#include "clients/dash/dash_model.h"
#include "clients/dash/dash_server.h"
#include "clients/dash/fan_out.h"
#include "common/stop_signals.h"

namespace {

// "1500x1500" (mm, as aibo-sim's yard flags) -> metres.
bool ParseYard(const std::string& text, double* width_m, double* depth_m) {
  const auto x = text.find('x');
  if (x == std::string::npos) return false;
  char* end = nullptr;
  const double w = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + x) return false;
  const double d = std::strtod(text.c_str() + x + 1, &end);
  if (*end != '\0' || !(w > 0) || !(d > 0)) return false;
  *width_m = w / 1000.0;
  *depth_m = d / 1000.0;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  // Stop signals are taken with sigwait; block them before gRPC starts threads.
  const sigset_t signals = aibo::BlockStopSignals();

  CLI::App app{"aibo-dash - the aibo-learn web dashboard"};
  std::string listen = "127.0.0.1:8080";
  std::string port_file;
  aibo::clients::ConnectionFlags connection;
  std::string sim, yard = "1500x1500";
  bool allow_remote = false;
  size_t client_queue = 256;
  size_t max_message_bytes = 64 * 1024;
  size_t max_connections = 128;
  double idle_timeout_s = 60, send_timeout_s = 30;
  app.add_option("--listen", listen, "HTTP address host:port (port 0 picks one)")
      ->capture_default_str();
  app.add_option("--port-file", port_file, "write the bound HTTP port here");
  // A viewer token is enough for reading; writes use the page's own token.
  aibo::clients::AddConnectionFlags(&app, &connection);
  app.add_option("--sim", sim, "aibo-sim's SimWorld address, to draw the yard");
  app.add_option("--yard", yard, "the simulator's yard WIDTHxDEPTH in mm")
      ->capture_default_str();
  app.add_flag("--allow-remote", allow_remote,
               "allow a non-loopback --listen address (the page has no login)");
  app.add_option("--client-queue", client_queue, "messages queued per open page")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-message-bytes", max_message_bytes,
                 "largest WebSocket message a page may send; larger ones close it")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-connections", max_connections,
                 "open HTTP and WebSocket connections; more are answered 503")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--idle-timeout", idle_timeout_s,
                 "seconds a connection may take to send a request or answer a ping")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 86400.0));
  app.add_option("--send-timeout", send_timeout_s,
                 "seconds a page may leave a message unread before it is dropped")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 86400.0));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  aibo::dash::AibodLinkOptions link_options;
  aibo::StatusOr<aibo::clients::Connection> aibod =
      aibo::clients::OpenConnection(connection);
  if (!aibod.ok()) {
    std::cerr << "aibo-dash: " << aibod.status().message() << "\n";
    return 2;
  }
  link_options.aibod = *aibod;
  link_options.sim_address = sim;
  if (!ParseYard(yard, &link_options.yard_width_m, &link_options.yard_depth_m)) {
    std::cerr << "aibo-dash: --yard: expected WIDTHxDEPTH in mm (e.g. 1500x1500), got '"
              << yard << "'\n";
    return 2;
  }

  aibo::dash::FanOut fan_out;
  aibo::dash::DashModel model({.fan_out = &fan_out, .recent_limit = 50});
  link_options.model = &model;
  aibo::dash::AibodLink link(link_options);

  aibo::dash::DashServerOptions server_options;
  server_options.listen = listen;
  server_options.allow_remote = allow_remote;
  server_options.fan_out = &fan_out;
  server_options.client_queue = client_queue;
  server_options.max_message_bytes = max_message_bytes;
  server_options.max_connections = max_connections;
  const auto ms = [](double s) {
    return std::chrono::milliseconds(static_cast<int64_t>(s * 1000));
  };
  server_options.idle_timeout = ms(idle_timeout_s);
  server_options.send_timeout = ms(send_timeout_s);
  server_options.snapshot = [&model] { return model.Snapshot(); };
  server_options.set_mode = [&link](const std::string& mode, const std::string& auth) {
    return link.SetMode(mode, auth);
  };
  aibo::dash::DashServer server(server_options);
  aibo::StatusOr<int> port = server.Start();
  if (!port.ok()) {
    std::cerr << "aibo-dash: " << port.status().message() << "\n";
    return 2;
  }
  if (!port_file.empty()) {
    const std::string tmp = port_file + ".tmp";
    std::ofstream(tmp) << *port << "\n";
    if (std::rename(tmp.c_str(), port_file.c_str()) != 0) {
      std::cerr << "aibo-dash: --port-file: cannot write '" << port_file << "'\n";
      return 2;
    }
  }
  link.Start();
  std::string host = listen.substr(0, listen.rfind(':'));
  std::cout << "aibo-dash: http://" << host << ":" << *port << "/ (aibod "
            << aibod->address() << (sim.empty() ? "" : ", sim " + sim) << ")"
            << std::endl;

  int sig = 0;
  sigwait(&signals, &sig);
  std::cout << "aibo-dash: stopping" << std::endl;
  link.Stop();
  server.Stop();
  return 0;
}
