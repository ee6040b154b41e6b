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

}  // namespace aibo::bench

#endif  // AIBO_BENCH_BENCH_PROCESS_H_
