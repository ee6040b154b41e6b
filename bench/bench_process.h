// What the process benchmarks share: starting a real binary, waiting for the
// port it writes to its --port-file, and the percentiles they print.
// Header-only; for bench/ alone.
#ifndef AIBO_BENCH_BENCH_PROCESS_H_
#define AIBO_BENCH_BENCH_PROCESS_H_

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "common/child_process.h"

namespace aibo::bench {

// Starts `bin` with `args`; null (having said why on stderr) when it cannot.
inline std::unique_ptr<ChildProcess> Spawn(const std::string& bin,
                                           std::vector<std::string> args) {
  ChildOptions o;
  o.args = std::move(args);
  StatusOr<std::unique_ptr<ChildProcess>> c = ChildProcess::Start(bin, std::move(o));
  if (!c.ok()) {
    std::fprintf(stderr, "%s\n", c.status().ToString().c_str());
    return nullptr;
  }
  return std::move(*c);
}

// The port `owner` wrote to `path`; -1 when it exits first, is null, or
// `timeout` passes.
inline int WaitForPortFile(const std::string& path, ChildProcess* owner,
                           std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
  if (owner == nullptr) return -1;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream in(path);
    int port = 0;
    if (in >> port && port > 0) return port;
    if (!owner->Running()) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return -1;
}

// The p-quantile (0..1) of `v` by nearest rank; 0 when `v` is empty.
inline double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(
      v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

// The two-sensor learner the daemon benchmarks run (Pink_Ball 0/1, Distance in
// four bins, memory 3), written as dir/aibod.toml; its path.
inline std::string WriteTwoSensorConfig(const std::string& dir) {
  const std::string path = dir + "/aibod.toml";
  std::ofstream(path) << "log_level = \"warn\"\n[learner]\nmemory_length = 3\n"
                      << "[[learner.sensors]]\nname = \"Pink_Ball\"\n"
                      << "kind = \"integer\"\nmin = 0\nmax = 1\n"
                      << "[[learner.sensors]]\nname = \"Distance\"\n"
                      << "kind = \"edges\"\nmin = 100\nmax = 900\n"
                      << "edges = [300, 500, 700]\n";
  return path;
}

// aibod (`bin`) with `config`, on a free loopback port, its store in
// dir/state, no /metrics. Its port goes to *port; null (having said so on
// stderr) when it did not start.
inline std::unique_ptr<ChildProcess> StartAibod(const std::string& bin,
                                                const std::string& dir,
                                                const std::string& config, int* port) {
  std::unique_ptr<ChildProcess> aibod = Spawn(
      bin, {"--config", config, "--listen", "127.0.0.1:0", "--port-file", dir + "/port",
            "--metrics-listen", "off", "--state-dir", dir + "/state"});
  *port = WaitForPortFile(dir + "/port", aibod.get());
  if (*port > 0) return aibod;
  std::fprintf(stderr, "aibod did not start\n");
  return nullptr;
}

}  // namespace aibo::bench

#endif  // AIBO_BENCH_BENCH_PROCESS_H_
