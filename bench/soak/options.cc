#include "bench/soak/options.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <set>

namespace aibo::soak {

std::optional<Options> ParseArgs(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::optional<double> {
      if (i + 1 >= argc) return std::nullopt;
      char* end = nullptr;
      const double v = std::strtod(argv[++i], &end);
      if (end == argv[i] || *end != '\0' || !(v >= 0)) return std::nullopt;
      return v;
    };
    std::optional<double> v;
    if (a == "--no-timing-targets") {
      o.timing_targets = false;
      continue;
    }
    if (a == "--keep") {
      o.keep = true;
      continue;
    }
    if (a == "--no-dreams") {
      o.dreams = false;
      continue;
    }
    if (a == "--sim-speed" && i + 1 < argc) {
      o.sim_speed = argv[++i];
      continue;
    }
    static const std::set<std::string> kNumeric = {
        "--minutes",           "--idle-s",       "--active-s",
        "--subscribers",       "--slow-every",   "--teleop-hz",
        "--frame-rate",        "--sample-s",     "--lease-ms",
        "--action-timeout-ms", "--memory-length"};
    if (!kNumeric.count(a)) {
      std::fprintf(stderr,
                   "soak: unknown option %s (see the top of bench/soak/main.cc)\n",
                   a.c_str());
      return std::nullopt;
    }
    v = value();
    if (!v) {
      std::fprintf(stderr, "soak: %s needs a number >= 0\n", a.c_str());
      return std::nullopt;
    }
    if (a == "--minutes")
      o.minutes = *v;
    else if (a == "--idle-s")
      o.idle_s = *v;
    else if (a == "--active-s")
      o.active_s = std::max(1.0, *v);
    else if (a == "--subscribers")
      o.subscribers = static_cast<int>(*v);
    else if (a == "--slow-every")
      o.slow_every = static_cast<int>(*v);
    else if (a == "--teleop-hz")
      o.teleop_hz = std::max(1.0, *v);
    else if (a == "--frame-rate")
      o.frame_rate = std::max(1, static_cast<int>(*v));
    else if (a == "--sample-s")
      o.sample_s = std::max(0.5, *v);
    else if (a == "--lease-ms")
      o.lease_ms = std::max(100, static_cast<int>(*v));
    else if (a == "--action-timeout-ms")
      o.action_timeout_ms = static_cast<int>(*v);
    else  // --memory-length, the last of kNumeric
      o.memory_length = static_cast<int>(*v);
  }
  return o;
}

}  // namespace aibo::soak
