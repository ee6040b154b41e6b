// Dreaming throughput: SARSA(lambda) updates per second over synthetic episodes
// (10^5 episodes, 10^6 transitions by default), tabular and with RBF over three
// continuous sensors, on one and two threads; and the time of a full RBF dream
// (passes until the tolerance is met).
//
// The state: three continuous sensors of 10 equal bins, a ball sensor (0/1),
// memory 2 over 8 actions. Episodes are seeded random walks: each action nudges
// the sensors; episodes ending close to the ball are praised, far from it
// without the ball scolded, the rest aborted.
//
// Usage: dream_bench [--episodes 100000] [--steps 10] [--passes 10] [--runs 3]
//                    [--full-passes 50]
// Prints medians of --runs runs; every figure comes from this run.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "learning/dreamer.h"
#include "learning/rng.h"

namespace aibo::learning {
namespace {

using Clock = std::chrono::steady_clock;
constexpr int kActions = 8;

struct Setup {
  StateSpace space;
  RewardModel reward;
  TdParams params;
  std::vector<DreamEpisode> episodes;
  uint64_t transitions = 0;
};

template <typename T>
T Must(StatusOr<T> v) {
  if (!v.ok()) {
    std::fprintf(stderr, "%s\n", v.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(v).value();
}

Setup MakeSetup(int episodes, int mean_steps, uint64_t seed) {
  std::vector<SensorSpec> sensors = {
      {"Distance", Must(Discretizer::EqualWidth(100, 900, 10)), {}},
      {"Pink_Ball_H", Must(Discretizer::EqualWidth(-20, 21, 10)), {}},
      {"Head_Pan", Must(Discretizer::EqualWidth(-82, 43, 10)), {}},
      {"Pink_Ball", Must(Discretizer::Integer(0, 1)), {}},
  };
  std::vector<ActionId> ids;
  for (int a = 0; a < kActions; ++a) ids.push_back(static_cast<ActionId>(a));
  Setup s{Must(StateSpace::Create(std::move(sensors), Must(ActionSet::Create(ids)), 2)),
          RewardModel{},
          TdParams{},
          {},
          0};
  s.params.algorithm = Algorithm::kSarsa;
  Rng rng(seed);
  const double lo[] = {100, -20, -82}, span[] = {800, 41, 125};
  s.episodes.reserve(episodes);
  for (int e = 0; e < episodes; ++e) {
    DreamEpisode ep;
    double x[3];
    for (int i = 0; i < 3; ++i) x[i] = lo[i] + span[i] * rng.Uniform();
    double ball = rng.Uniform() < 0.5 ? 0 : 1;
    auto frame = [&] { return std::vector<double>{x[0], x[1], x[2], ball}; };
    ep.start_raw = frame();
    // Lengths 1 .. 2*mean-1, mean `mean_steps`.
    const int steps = 1 + static_cast<int>(rng.Below(2 * mean_steps - 1));
    ShortTermMemory memory(2);
    for (int t = 0; t < steps; ++t) {
      const int a = static_cast<int>(rng.Below(kActions));
      for (int i = 0; i < 3; ++i) {
        const double dx = (rng.Uniform() - 0.5 + 0.05 * (a - 3.5)) * 0.15 * span[i];
        x[i] = std::clamp(x[i] + dx, lo[i], lo[i] + span[i]);
      }
      if (rng.Uniform() < 0.05) ball = 1 - ball;
      memory.Push(a);
      ep.steps.push_back(DreamStep{frame(), static_cast<ActionId>(a)});
    }
    // Praise close to the ball, scolding far from it with no ball in sight; the
    // rest of the episodes are aborted.
    const bool near = x[0]<260, far = x[0]> 740;
    ep.outcome = near && ball == 1  ? Outcome::kSuccess
                 : far && ball == 0 ? Outcome::kFailure
                                    : Outcome::kAborted;
    if (ep.outcome != Outcome::kAborted) {
      const StateKey last = Must(s.space.Encode(ep.steps.back().raw, memory));
      s.reward.RecordFinal(TransitionKey{false, 0, -1, last},
                           ep.outcome == Outcome::kSuccess);
    }
    ep.end_time_micros = e;
    ep.mode = "online";
    s.transitions += ep.steps.size();
    s.episodes.push_back(std::move(ep));
  }
  return s;
}

struct Run {
  double total_seconds = 0;
  double pass_updates_per_second = 0;  // passes 2..N, preparation excluded
  double updates_per_second = 0;       // everything included
  int passes = 0;
  bool converged = false;
  double max_change = 0;
  size_t states = 0;
};

Run DreamOnce(const Setup& s, bool rbf, int threads, int passes, double tolerance) {
  DreamOptions o;
  o.max_passes = passes;
  o.tolerance = tolerance;
  o.rbf = rbf;
  o.threads = threads;
  std::vector<Clock::time_point> stamps;
  o.progress = [&](const DreamProgress&) { stamps.push_back(Clock::now()); };
  const QTable start(kActions);
  const Clock::time_point t0 = Clock::now();
  DreamResult r = Must(Dream(s.space, s.reward, s.params, start, s.episodes, o));
  const double total = std::chrono::duration<double>(Clock::now() - t0).count();
  Run run;
  run.total_seconds = total;
  run.passes = r.passes;
  run.converged = r.converged;
  run.max_change = r.max_change;
  run.states = r.states;
  run.updates_per_second = r.updates / total;
  if (stamps.size() >= 2) {
    const double dt =
        std::chrono::duration<double>(stamps.back() - stamps.front()).count();
    run.pass_updates_per_second = s.transitions * (stamps.size() - 1) / dt;
  }
  return run;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int Main(int argc, char** argv) {
  int episodes = 100000, steps = 10, passes = 10, runs = 3;
  DreamOptions full;  // the defaults, but for --full-passes
  for (int i = 1; i + 1 < argc; i += 2) {
    const int value = static_cast<int>(std::atof(argv[i + 1]));
    if (!std::strcmp(argv[i], "--episodes")) episodes = value;
    if (!std::strcmp(argv[i], "--steps")) steps = value;
    if (!std::strcmp(argv[i], "--passes")) passes = value;
    if (!std::strcmp(argv[i], "--runs")) runs = value;
    if (!std::strcmp(argv[i], "--full-passes")) full.max_passes = value;
  }
  const Setup s = MakeSetup(episodes, std::max(steps, 1), 42);
  std::printf(
      "dream_bench: %d episodes, %llu transitions, %d actions, %zu reward entries\n",
      episodes, static_cast<unsigned long long>(s.transitions), kActions,
      s.reward.size());
  std::printf("fixed %d passes (tolerance 0), medians of %d runs\n\n", passes, runs);
  std::printf("%-9s %7s %8s %16s %16s %9s\n", "mode", "threads", "states",
              "pass updates/s", "all-in updates/s", "total s");
  for (bool rbf : {false, true}) {
    for (int threads : {1, 2}) {
      std::vector<double> pass_rate, rate, total;
      size_t states = 0;
      for (int k = 0; k < runs; ++k) {
        const Run r = DreamOnce(s, rbf, threads, passes, 0.0);
        pass_rate.push_back(r.pass_updates_per_second);
        rate.push_back(r.updates_per_second);
        total.push_back(r.total_seconds);
        states = r.states;
      }
      std::printf("%-9s %7d %8zu %16.3e %16.3e %9.2f\n", rbf ? "rbf" : "tabular", threads,
                  states, Median(pass_rate), Median(rate), Median(total));
    }
  }
  std::printf("\nfull dreams (max %d passes, tolerance %g):\n", full.max_passes,
              full.tolerance);
  for (bool rbf : {false, true}) {
    for (int threads : {1, 2}) {
      std::vector<double> total;
      Run last;
      for (int k = 0; k < runs; ++k) {
        last = DreamOnce(s, rbf, threads, full.max_passes, full.tolerance);
        total.push_back(last.total_seconds);
      }
      std::printf(
          "  %-7s threads %d: %6.2f s median, %d passes, %s (last max change %.2e)\n",
          rbf ? "rbf" : "tabular", threads, Median(total), last.passes,
          last.converged ? "converged" : "pass limit", last.max_change);
    }
  }
  return 0;
}

}  // namespace
}  // namespace aibo::learning

int main(int argc, char** argv) { return aibo::learning::Main(argc, argv); }
