// The soak's figures: memory and descriptors per process, the learner's
// growth, frame -> command latency in the idle phase and the soak, the
// person's commands, the dreams, every subscriber's events, the exit codes -
// printed, each against its target (bench/soak/main.cc states them).
#ifndef AIBO_BENCH_SOAK_REPORT_H_
#define AIBO_BENCH_SOAK_REPORT_H_

#include <cstddef>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "aibo/v1/control.pb.h"
#include "bench/soak/latency_probe.h"
#include "bench/soak/options.h"
#include "bench/soak/sampler.h"
#include "bench/soak/subscriber.h"
#include "bench/soak/teleop_person.h"

namespace aibo::soak {

struct SoakOutcome {
  std::vector<Sampler::Sample> samples;
  std::vector<std::string> names;  // the processes, in the samples' order
  // Indices into samples: the idle phase's start, the soak's start (after
  // the first dream), its end, and 3 s after the subscribers left.
  size_t idle_mark = 0, start_mark = 0, end_mark = 0, after_mark = 0;
  v1::StatusReply learner_start, learner_end;
  LatencyProbe::Samples idle, soak;
  std::map<std::string, std::pair<int, std::string>> faults;
  Teleop::Stats teleop;
  int dreams = 0, dreams_installed = 0;
  std::vector<std::string> dream_problems;
  std::string mode_problem;
  std::vector<Subscriber::Figures> subscribers;
  std::vector<int> exit_codes;  // rcode-bridge, aibod, aibo-sim
  bool failed_early = false, alive = true, interrupted = false;
  std::string load_after;
  std::string dir;  // the logs' and store's directory
};

// Prints the figures and the verdict; true when every target was met.
bool Report(const Options& o, const SoakOutcome& r);

}  // namespace aibo::soak

#endif  // AIBO_BENCH_SOAK_REPORT_H_
