#include "bench/soak/processes.h"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include "bench/soak/soak_common.h"

namespace aibo::soak {

std::string WaitForListening(const std::string& path, ChildProcess* owner) {
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (owner != nullptr && Clock::now() < deadline && owner->Running()) {
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
      const size_t at = line.find("listening on ");
      if (at != std::string::npos) return line.substr(at + 13);
    }
    std::this_thread::sleep_for(milliseconds(20));
  }
  return "";
}

ChildOptions Logged(const std::string& dir, const std::string& name,
                    std::vector<std::string> args) {
  ChildOptions o;
  o.args = std::move(args);
  o.stdout_to = ChildOptions::Stdout::kFile;
  o.stdout_path = dir + "/" + name + ".out";
  o.stderr_path = dir + "/" + name + ".err";
  return o;
}

std::unique_ptr<ChildProcess> Start(const std::string& bin, ChildOptions o) {
  StatusOr<std::unique_ptr<ChildProcess>> c = ChildProcess::Start(bin, std::move(o));
  if (!c.ok()) {
    std::fprintf(stderr, "soak: %s\n", c.status().ToString().c_str());
    return nullptr;
  }
  return std::move(*c);
}

bool WriteConfig(const std::string& config, const std::string& path, int m) {
  std::ifstream in(config);
  std::ostringstream out;
  bool set = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("memory_length", 0) == 0) {
      line = "memory_length = " + std::to_string(m);
      set = true;
    }
    out << line << '\n';
  }
  if (!set) {
    std::fprintf(stderr, "soak: %s has no memory_length line to set\n", config.c_str());
    return false;
  }
  std::ofstream(path) << out.str();
  return true;
}

}  // namespace aibo::soak
