// The soak's command line (bench/soak/main.cc lists the options).
#ifndef AIBO_BENCH_SOAK_OPTIONS_H_
#define AIBO_BENCH_SOAK_OPTIONS_H_

#include <optional>
#include <string>

namespace aibo::soak {

struct Options {
  double minutes = 10;
  double idle_s = 60;
  double active_s = 40;
  int subscribers = 50;
  int slow_every = 10;
  double teleop_hz = 50;
  int frame_rate = 30;
  std::string sim_speed = "10";
  double sample_s = 5;
  int lease_ms = 2000;
  int action_timeout_ms = 5000;
  int memory_length = -1;  // -1: deploy/aibod.toml's
  bool timing_targets = true;
  bool keep = false;
  bool dreams = true;
};

// Options from argv; nullopt (having said why on stderr) on a bad one.
std::optional<Options> ParseArgs(int argc, char** argv);

}  // namespace aibo::soak

#endif  // AIBO_BENCH_SOAK_OPTIONS_H_
