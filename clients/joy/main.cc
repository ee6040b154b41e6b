// aibo-joy: joystick and keyboard teleop for aibod. See README.md.
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "clients/common/connection_flags.h"
#include "clients/joy/joy_app.h"
#include "common/mutex.h"
#include "common/stop_signals.h"

int main(int argc, char** argv) {
  // SIGINT/SIGTERM are taken with sigwait. Block them before anything starts a
  // thread (gRPC and SDL do), so none of those threads dies of them.
  const sigset_t signals = aibo::BlockStopSignals();

  CLI::App app{
      "aibo-joy - drive the robot through aibod with a game controller or the "
      "keyboard"};
  aibo::clients::ConnectionFlags connection;
  std::string config;
  bool keyboard = false, list = false;
  // Driving needs an operator token.
  aibo::clients::AddConnectionFlags(&app, &connection);
  app.add_option("--config", config,
                 "mapping file (see deploy/joy-default.toml; default: its built-in "
                 "copy)");
  app.add_flag("--keyboard", keyboard, "drive with the terminal's keys instead of a pad");
  app.add_flag("--list", list, "list the joysticks and game controllers SDL sees");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  aibo::Mutex out_mu;
  auto print = [&out_mu](const std::string& line) {
    aibo::MutexLock lock(&out_mu);
    std::cout << line << std::endl;
  };
  auto fail = [&out_mu](const aibo::Status& s) {
    aibo::MutexLock lock(&out_mu);
    std::cerr << "aibo-joy: " << s.message() << std::endl;
    return s.code() == aibo::StatusCode::kInvalidArgument ||
                   s.code() == aibo::StatusCode::kNotFound
               ? 2
               : 1;
  };

  if (list) {
    aibo::Status s = aibo::joy::ListPads(print);
    return s.ok() ? 0 : fail(s);
  }

  aibo::joy::JoyOptions options;
  options.print = print;
  aibo::StatusOr<aibo::clients::Connection> aibod =
      aibo::clients::OpenConnection(connection);
  if (!aibod.ok()) return fail(aibod.status());
  options.aibod = *std::move(aibod);
  if (!config.empty()) {
    aibo::StatusOr<aibo::joy::JoyMapping> mapping = aibo::joy::LoadJoyMappingFile(config);
    if (!mapping.ok()) return fail(mapping.status());
    options.mapping = *std::move(mapping);
  }

  std::atomic<bool> stop{false};
  options.stop = &stop;
  std::thread waiter([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    stop = true;
  });

  const aibo::Status s = keyboard ? aibo::joy::RunKeyboardTeleop(options, STDIN_FILENO)
                                  : aibo::joy::RunPadTeleop(options);
  if (!stop.load()) pthread_kill(waiter.native_handle(), SIGTERM);  // wake sigwait
  waiter.join();
  return s.ok() ? 0 : fail(s);
}
