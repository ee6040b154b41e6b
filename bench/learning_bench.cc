// Online step cost of the learning core: observe + choose + update with traces,
// memory 3 over 24 actions, on tables of 10^5 .. 10^8 stored values, for Watkins
// Q(lambda) and SARSA(lambda) (Q(lambda) also with fill_unvisited along both
// walk sensors, and with the recommended profile: fill, transition-keyed
// entries, confirmed finals, untried actions below taught ones, passages
// counted); and the same work done by a reference learner
// written the straightforward way (std::unordered_map rows, a std::vector of
// trace entries, softmax with std::exp), for the ratio.
//
// Usage: learning_bench [--max-values 1e8] [--steps 200000]
// Prints one table; every figure comes from this run.
#include <malloc.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "learning/learner_config.h"
#include "learning/learner_profile.h"
#include "learning/rng.h"
#include "learning/td_learner.h"

namespace aibo::learning {
namespace {

using Clock = std::chrono::steady_clock;
constexpr int kActions = 24;
constexpr int kMemory = 3;
constexpr int kEpisodeSteps = 50;  // praise or scolding every 50 steps
constexpr int kCommandEvery = 40;  // a person's command now and then

size_t HeapInUse() {
  struct mallinfo2 mi = mallinfo2();
  return mi.uordblks + mi.hblkhd;
}

// The event stream both learners see: frames, and which steps a person commands.
// Sensor Z is 1 only on the frame a person judges at the end of an episode, so
// the final states recorded never lie on the walk itself and every episode runs
// its full length (as the thesis's did: a pattern, then praise or scolding).
struct World {
  explicit World(uint64_t seed, int bins) : rng(seed), bins(bins) {}
  void Frame(double* raw, bool judged) {
    raw[0] = (rng.Below(bins) + 0.5) / bins;
    raw[1] = (rng.Below(bins) + 0.5) / bins;
    raw[2] = judged ? 1 : 0;
  }
  Rng rng;
  int bins;
};

// kFill: states that learnt nothing borrow their neighbours' values along X and
// Y; kBefore: aibod's defaults before the profile existed (fill, transition-
// keyed finals and commands, evidence counts, no revisited finals); and
// kRecommended: the recommended profile over the same task, which adds
// confirmed finals, untried actions below taught ones, passages, evidence
// weighed by consistency and a person's delay (0.2-2 s; a step is 100 ms).
enum class Variant { kPlain, kFill, kBefore, kRecommended };

const char* VariantName(Variant v) {
  switch (v) {
    case Variant::kPlain:
      return "ours";
    case Variant::kFill:
      return "ours+fill";
    case Variant::kBefore:
      return "ours+prev";
    case Variant::kRecommended:
      break;
  }
  return "ours+rec";
}

LearnerConfig BenchConfig(Algorithm algorithm, int bins, Variant variant) {
  LearnerConfig c;
  c.sensors = {{"X", *Discretizer::EqualWidth(0, 1, bins), {}},
               {"Y", *Discretizer::EqualWidth(0, 1, bins), {}},
               {"Z", *Discretizer::Integer(0, 1), {}}};
  c.actions = ActionSet();
  c.memory_length = kMemory;
  c.td.algorithm = algorithm;
  c.policy.beta = 50;
  c.td.instant_replays = 1;
  if (variant != Variant::kPlain) c.fill_unvisited = {"X", "Y"};
  if (variant == Variant::kBefore) {
    c.reward.remote_control_reward = 0.2;
    c.reward.final_key = FinalKey::kTransition;
    c.reward.rc_key = FinalKey::kTransition;
    c.reward.resolve_by_evidence = true;
    c.reward.skip_revisited_finals = true;
  }
  if (variant == Variant::kRecommended) {
    ApplyProfile(
        LearnerProfile::kRecommended,
        [](std::string_view key) { return key == "fill_unvisited"; }, &c);
  }
  return c;
}

// ---------------------------------------------------------------------------
// The reference: what a competent engineer writes in an afternoon.
class ReferenceLearner {
 public:
  ReferenceLearner(Algorithm algorithm, int bins, uint64_t seed)
      : sarsa_(algorithm == Algorithm::kSarsa), bins_(bins), rng_(seed) {}

  bool has_state() const { return has_state_; }

  void Observe(const double* raw) {
    const uint64_t next = Key(raw);
    if (!pending_) {
      current_ = next;
      has_state_ = true;
      return;
    }
    pending_ = false;
    if (person_) rc_.insert(next);
    double r = 0;
    bool final = false;
    if (negative_.count(next)) {
      r = -1, final = true;
    } else if (positive_.count(next)) {
      r = 1, final = true;
    } else if (rc_.count(next)) {
      r = 0.2;
    }
    Row& row = table_[from_];
    auto it = table_.find(next);
    const double max_next = final || it == table_.end()
                                ? 0
                                : *std::max_element(it->second.begin(), it->second.end());
    if (sarsa_ && !final) {
      waiting_ = true;
      wait_r_ = r;
      wait_from_ = &row;
      wait_action_ = action_;
      wait_key_ = from_;
    } else {
      Update(from_, &row, action_, r + 0.95 * max_next, sarsa_ || greedy_);
    }
    if (person_)
      row[action_] += static_cast<float>(0.3 * (r + 0.95 * max_next - row[action_]));
    last_from_ = from_;
    current_ = next;
    if (final) EndEpisode();
  }

  void Choose() {
    auto it = table_.find(current_);
    Row zero{};
    const Row& row = it == table_.end() ? zero : it->second;
    const double max = *std::max_element(row.begin(), row.end());
    std::array<double, kActions> p;
    double sum = 0;
    for (int a = 0; a < kActions; ++a) sum += p[a] = std::exp(50.0 * (row[a] - max));
    double u = rng_.Uniform() * sum;
    int a = 0;
    while (a < kActions - 1 && (u -= p[a]) >= 0) ++a;
    Act(a, false);
  }

  void Act(int a, bool person) {
    auto it = table_.find(current_);
    const double qa = it == table_.end() ? 0 : it->second[a];
    const double max =
        it == table_.end() ? 0 : *std::max_element(it->second.begin(), it->second.end());
    if (waiting_) {
      Update(wait_key_, wait_from_, wait_action_, wait_r_ + 0.95 * qa, true);
      waiting_ = false;
    }
    greedy_ = qa >= max;
    person_ = person;
    action_ = a;
    from_ = current_;
    pending_ = true;
    memory_[2] = memory_[1];
    memory_[1] = memory_[0];
    memory_[0] = a + 1;
  }

  void Feedback(bool positive) {
    const double r = positive ? 1 : -1;
    (positive ? positive_ : negative_).insert(current_);
    // The last transition is learnt again as final.
    Row& row = table_[last_from_];
    Update(last_from_, &row, action_, r, true);
    EndEpisode();
  }

  size_t values() const { return table_.size() * kActions; }
  size_t live_traces() const { return traces_.size(); }

 private:
  using Row = std::array<float, kActions>;
  struct Trace {
    uint64_t key;
    Row* row;
    int action;
    float e;
  };

  uint64_t Key(const double* raw) const {
    const uint64_t x =
        std::min<uint64_t>(bins_ - 1, static_cast<uint64_t>(raw[0] * bins_));
    const uint64_t y =
        std::min<uint64_t>(bins_ - 1, static_cast<uint64_t>(raw[1] * bins_));
    const uint64_t z = raw[2] > 0.5;
    return (((x * bins_ + y) * 2 + z) * 25 + memory_[0]) * 625 + memory_[1] * 25 +
           memory_[2];
  }

  void Update(uint64_t key, Row* row, int a, double target, bool keep) {
    const double delta = target - (*row)[a];
    bool found = false;
    for (Trace& t : traces_) {
      if (t.key == key && t.action == a) {
        t.e = 1;
        found = true;
      }
    }
    if (!found) traces_.push_back({key, row, a, 1});
    std::vector<Trace> live;
    for (Trace& t : traces_) {
      (*t.row)[t.action] += static_cast<float>(0.3 * delta * t.e);
      t.e = keep ? t.e * 0.855f : 0.0f;
      if (t.e >= 1e-3f) live.push_back(t);
    }
    traces_.swap(live);
  }

  void EndEpisode() {
    traces_.clear();
    memory_ = {0, 0, 0};
    has_state_ = pending_ = waiting_ = false;
  }

  bool sarsa_;
  int bins_;
  Rng rng_;
  std::unordered_map<uint64_t, Row> table_;
  std::unordered_set<uint64_t> rc_, positive_, negative_;
  std::vector<Trace> traces_;
  std::array<int, kMemory> memory_{0, 0, 0};
  uint64_t current_ = 0, from_ = 0, wait_key_ = 0, last_from_ = 0;
  bool has_state_ = false, pending_ = false, person_ = false, greedy_ = true,
       waiting_ = false;
  int action_ = 0, wait_action_ = 0;
  double wait_r_ = 0;
  Row* wait_from_ = nullptr;
};

// ---------------------------------------------------------------------------
struct Figures {
  double median_ns = 0, p99_ns = 0, steps_per_s = 0, live_traces = 0, bytes_per_value = 0;
  size_t values = 0;
};

Figures Summarize(std::vector<double>& ns, double overhead, double live, size_t values,
                  size_t bytes, double seconds) {
  std::sort(ns.begin(), ns.end());
  Figures f;
  f.median_ns = std::max(0.0, ns[ns.size() / 2] - overhead);
  f.p99_ns = std::max(0.0, ns[ns.size() * 99 / 100] - overhead);
  f.steps_per_s = ns.size() / seconds;
  f.live_traces = live;
  f.values = values;
  f.bytes_per_value = static_cast<double>(bytes) / std::max<size_t>(1, values);
  return f;
}

double TimerOverhead() {
  std::vector<double> d(100000);
  for (double& x : d) {
    const auto a = Clock::now();
    const auto b = Clock::now();
    x = std::chrono::duration<double, std::nano>(b - a).count();
  }
  std::sort(d.begin(), d.end());
  return d[d.size() / 2];
}

// Drives either learner through the same kind of life: frames, choices, a
// person's command every kCommandEvery steps, praise/scold every kEpisodeSteps.
template <typename StepFn, typename FeedbackFn>
void Live(World& world, long steps, StepFn step, FeedbackFn feedback,
          std::vector<double>* ns) {
  double raw[3];
  for (long i = 0; i < steps; ++i) {
    world.Frame(raw, i % kEpisodeSteps == kEpisodeSteps - 1);
    const bool person = i % kCommandEvery == kCommandEvery - 1;
    const int command = static_cast<int>(world.rng.Below(kActions));
    if (ns) {
      const auto t0 = Clock::now();
      step(raw, person, command);
      const auto t1 = Clock::now();
      (*ns)[i] = std::chrono::duration<double, std::nano>(t1 - t0).count();
    } else {
      step(raw, person, command);
    }
    if (i % kEpisodeSteps == kEpisodeSteps - 1) feedback(world.rng.Below(4) != 0);
  }
}

// `warmup` steps of Live, then `forget` (what the warm-up counted), then
// ns->size() timed steps, each one's nanoseconds in *ns; returns the seconds
// the timed steps took.
template <typename StepFn, typename FeedbackFn, typename ForgetFn>
double WarmThenTime(World& world, long warmup, StepFn step, FeedbackFn feedback,
                    ForgetFn forget, std::vector<double>* ns) {
  Live(world, warmup, step, feedback, nullptr);
  forget();
  const auto t0 = Clock::now();
  Live(world, static_cast<long>(ns->size()), step, feedback, ns);
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

Figures RunOurs(Algorithm algorithm, int bins, Variant variant, long warmup, long steps,
                double overhead) {
  const size_t heap0 = HeapInUse();
  // 100 ms a step, so the recommended profile's delay credit keeps its steps.
  struct StepClock final : learning::Clock {
    int64_t NowMicros() const override { return now += 100'000; }
    mutable int64_t now = 0;
  } clock;
  auto made = MakeLearner(BenchConfig(algorithm, bins, variant), {.seed = 42, .clock = &clock});
  Learner& l = **made;
  World world(7, bins);
  Choice choice;
  double live_sum = 0;
  long live_n = 0;
  auto step = [&](const double* raw, bool person, int command) {
    auto r = l.Observe(std::span<const double>(raw, 3));
    live_sum += r->live_traces;
    live_n += r->transition;
    if (!l.has_state()) return;
    if (person) {
      (void)l.Command(static_cast<ActionId>(command));
    } else {
      (void)l.ChooseInto(&choice);
    }
  };
  auto feedback = [&](bool positive) {
    if (!l.has_state()) return;
    (void)(positive ? l.Praise() : l.Scold());
  };
  auto forget = [&] { live_sum = 0, live_n = 0; };
  std::vector<double> ns(steps);
  const double seconds = WarmThenTime(world, warmup, step, feedback, forget, &ns);
  const QTable* q = l.q_table();
  (void)heap0;
  return Summarize(ns, overhead, live_sum / std::max(1L, live_n), q->num_values(),
                   q->MemoryBytes(), seconds);
}

Figures RunReference(Algorithm algorithm, int bins, long warmup, long steps,
                     double overhead) {
  const size_t heap0 = HeapInUse();
  auto* ref = new ReferenceLearner(algorithm, bins, 42);
  World world(7, bins);
  double live_sum = 0;
  long live_n = 0;
  auto step = [&](const double* raw, bool person, int command) {
    ref->Observe(raw);
    live_sum += ref->live_traces();
    ++live_n;
    if (!ref->has_state()) return;
    if (person) {
      ref->Act(command, true);
    } else {
      ref->Choose();
    }
  };
  auto feedback = [&](bool positive) { ref->Feedback(positive); };
  auto forget = [&] { live_sum = 0, live_n = 0; };
  std::vector<double> ns(steps);
  const double seconds = WarmThenTime(world, warmup, step, feedback, forget, &ns);
  const size_t bytes = HeapInUse() - heap0 - ns.size() * sizeof(double);
  Figures f = Summarize(ns, overhead, live_sum / std::max(1L, live_n), ref->values(),
                        bytes, seconds);
  delete ref;
  return f;
}

}  // namespace
}  // namespace aibo::learning

int main(int argc, char** argv) {
  using namespace aibo::learning;
  double max_values = 1e8;
  long steps = 200000;
  bool with_reference = true;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--max-values") && i + 1 < argc) {
      max_values = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--steps") && i + 1 < argc) {
      steps = std::atol(argv[++i]);
    } else if (!std::strcmp(argv[i], "--no-reference")) {
      with_reference = false;
    } else {
      std::fprintf(
          stderr,
          "usage: learning_bench [--max-values N] [--steps N] [--no-reference]\n");
      return 2;
    }
  }
  const double overhead = TimerOverhead();
  std::printf(
      "learning_bench: online step = observe + choose + update, memory 3, 24 actions\n");
  std::printf("timer overhead %.1f ns subtracted; %ld measured steps per row\n\n",
              overhead, steps);
  std::printf("%-7s %-6s %-9s %12s %9s %9s %12s %7s %9s %8s\n", "algo", "target",
              "learner", "values", "median", "p99", "steps/s", "traces", "B/value",
              "speedup");
  for (double target : {1e5, 1e6, 1e7, 1e8}) {
    if (target > max_values) break;
    // Enough possible states that ~90% of them hold the target after warm-up.
    const double states = target / kActions;
    const int bins =
        std::max(1, static_cast<int>(std::ceil(std::sqrt(states / 0.9 / 13824.0))));
    const double possible = bins * bins * 13824.0;
    const long warmup =
        static_cast<long>(possible * -std::log(1 - std::min(0.9, states / possible)));
    for (Algorithm algo : {Algorithm::kWatkinsQ, Algorithm::kSarsa}) {
      const Figures ours = RunOurs(algo, bins, Variant::kPlain, warmup, steps, overhead);
      const Figures ref =
          with_reference ? RunReference(algo, bins, warmup, steps, overhead) : Figures{};
      const char* name = algo == Algorithm::kWatkinsQ ? "Q(l)" : "SARSA(l)";
      std::printf("%-7s %-6.0e %-9s %12zu %7.0fns %7.0fns %12.0f %7.1f %9.2f %7.2fx\n",
                  name, target, "ours", ours.values, ours.median_ns, ours.p99_ns,
                  ours.steps_per_s, ours.live_traces, ours.bytes_per_value,
                  ref.median_ns / ours.median_ns);
      std::printf("%-7s %-6.0e %-9s %12zu %7.0fns %7.0fns %12.0f %7.1f %9.2f\n", name,
                  target, "reference", ref.values, ref.median_ns, ref.p99_ns,
                  ref.steps_per_s, ref.live_traces, ref.bytes_per_value);
      if (algo == Algorithm::kWatkinsQ) {
        // The same life with fill_unvisited along X and Y: a new state's row is
        // read from up to four neighbours first.
        for (Variant v : {Variant::kFill, Variant::kBefore, Variant::kRecommended}) {
          const Figures f = RunOurs(algo, bins, v, warmup, steps, overhead);
          std::printf(
              "%-7s %-6.0e %-9s %12zu %7.0fns %7.0fns %12.0f %7.1f %9.2f %7.2fx\n", name,
              target, VariantName(v), f.values, f.median_ns, f.p99_ns, f.steps_per_s,
              f.live_traces, f.bytes_per_value, ref.median_ns / f.median_ns);
        }
      }
      std::fflush(stdout);
    }
  }
  return 0;
}
