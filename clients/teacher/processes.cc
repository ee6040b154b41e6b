// The seed's processes: aibo-sim, aibod and rcode-bridge started on free
// loopback ports, and stopped by pid at the end.
#include "clients/teacher/detail/processes.h"

#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <thread>

#include "clients/teacher/detail/seed_run.h"
#include "common/mutex.h"

namespace aibo::teacher::detail {

StatusOr<std::unique_ptr<ChildProcess>> StartChild(const std::string& binary,
                                                   std::vector<std::string> args,
                                                   bool pipe_stdout,
                                                   const std::string& log_path) {
  ChildOptions o;
  o.args = std::move(args);
  o.stdout_to =
      pipe_stdout ? ChildOptions::Stdout::kPipe : ChildOptions::Stdout::kWithStderr;
  o.stderr_path = log_path;
  StatusOr<std::unique_ptr<ChildProcess>> child =
      ChildProcess::Start(binary, std::move(o));
  if (child.status().code() == StatusCode::kNotFound) {
    return NotFoundError(child.status().message() + " (build it, or pass its path)");
  }
  return child;
}

StatusOr<int> WaitForPortFile(const std::string& path, milliseconds timeout,
                              ChildProcess* owner) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    std::ifstream in(path);
    int port = 0;
    if (in >> port && port > 0) return port;
    if (owner != nullptr && !owner->Running()) {
      return UnavailableError(owner->name() + " exited before serving (see its log)");
    }
    std::this_thread::sleep_for(milliseconds(20));
  }
  return DeadlineExceededError("no port in '" + path + "' within " +
                               std::to_string(timeout.count()) + " ms");
}

Status SeedRun::StartProcesses() {
  dir_ = o_.work_dir;
  mkdir(dir_.c_str(), 0755);
  const std::string state = dir_ + "/state";
  mkdir(state.c_str(), 0755);
  const World& w = s_.world;
  std::vector<std::string> sim_args = {
      "--port",           "0",
      "--control-listen", "127.0.0.1:0",
      "--seed",           std::to_string(o_.seed),
      "--speed",          w.speed == 0 ? std::string("max") : std::to_string(w.speed),
      "--noise",          std::to_string(w.noise),
      "--yard-width",     std::to_string(w.yard_width_mm),
      "--yard-depth",     std::to_string(w.yard_depth_mm),
      "--no-ball"};
  if (w.busy_lab) sim_args.push_back("--busy-lab");
  episode_log_.open(dir_ + "/episodes.log", std::ios::app);
  AIBO_ASSIGN_OR_RETURN(
      sim_, StartChild(o_.binaries.sim, sim_args, true, dir_ + "/aibo-sim.log"));
  for (std::string* addr : {&robot_addr_, &control_addr_}) {
    StatusOr<std::string> line = sim_->ReadLine(milliseconds(20000));
    if (!line.ok())
      return line.status().WithContext("aibo-sim (log " + dir_ + "/aibo-sim.log)");
    *addr = line->substr(line->rfind(' ') + 1);
  }
  const std::string config = AibodConfig(s_, o_.seed);
  const std::string config_path = dir_ + "/aibod.toml";
  AIBO_RETURN_IF_ERROR(WriteFile(config_path, config));
  const std::string port_file = dir_ + "/aibod.port";
  std::remove(port_file.c_str());
  AIBO_ASSIGN_OR_RETURN(
      aibod_,
      StartChild(o_.binaries.aibod,
                 {"--config", config_path, "--listen", "127.0.0.1:0", "--port-file",
                  port_file, "--state-dir", state, "--metrics-listen", "off"},
                 false, dir_ + "/aibod.log"));
  StatusOr<int> port = WaitForPortFile(port_file, milliseconds(30000), aibod_.get());
  if (!port.ok()) {
    StatusOr<std::string> text = ReadFile(dir_ + "/aibod.log");
    std::string log = text.ok() ? *text : std::string();
    while (!log.empty() && log.back() == '\n') log.pop_back();
    const size_t nl = log.rfind('\n');
    return port.status().WithContext("aibod (log " + dir_ + "/aibod.log" +
                                     (log.empty() ? "" : ": " + log.substr(nl + 1)) +
                                     ")");
  }
  aibod_addr_ = "127.0.0.1:" + std::to_string(*port);
  std::vector<std::string> bridge_args = {
      "--robot",   robot_addr_,         "--aibod",      aibod_addr_,
      "--actions", o_.binaries.actions, "--frame-rate", "20"};
  // A held action waits for the person: give it aibod's time, not the bridge's,
  // and poll it often, since it finishes at the first poll after its release.
  if (lockstep_) {
    bridge_args.insert(bridge_args.end(),
                       {"--action-timeout", "30000", "--wait-poll", "5"});
  }
  AIBO_ASSIGN_OR_RETURN(bridge_, StartChild(o_.binaries.bridge, bridge_args, false,
                                            dir_ + "/rcode-bridge.log"));
  return Status::Ok();
}

void SeedRun::Shutdown() {
  if (stopping_.exchange(true)) return;
  if (heartbeat_.joinable()) heartbeat_.join();
  if (teleop_) {
    {
      MutexLock lock(&teleop_mu_);
      teleop_->WritesDone();
    }
    teleop_ctx_.TryCancel();
  }
  if (teleop_reader_.joinable()) teleop_reader_.join();
  if (events_) events_ctx_.TryCancel();
  if (events_reader_.joinable()) events_reader_.join();
  if (bridge_) bridge_->Stop();
  if (aibod_) aibod_->Stop(std::chrono::seconds(10));
  if (sim_) sim_->Stop();
}

}  // namespace aibo::teacher::detail
