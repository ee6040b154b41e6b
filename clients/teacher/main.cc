// aibo-teacher: a scripted person who runs the thesis's experiments from
// scenario files (experiments/*.toml) on the real processes and writes the
// results table and plot.
//
//   aibo-teacher run SCENARIO [--seeds 20] [--jobs N] [--learner baseline]
//                             [--set key=value ...] [--feedback-delay MS]
//                             [--wrong-feedback RATE] [--name NAME] [--out DIR]
//   aibo-teacher report SCENARIO [--name NAME] [--out DIR] [--baseline NAME]
//   aibo-teacher check SCENARIO [--set key=value ...] [--aibod PATH]
//   aibo-teacher compare A B [--out DIR]
#include <limits.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "clients/teacher/compare.h"
#include "clients/teacher/runner.h"
#include "clients/teacher/scenario.h"
#include "clients/teacher/session.h"
#include "common/stop_signals.h"

namespace {

using namespace aibo::teacher;

// Next to this executable in the build tree (relative paths from CMake).
std::string BesideSelf(const char* relative) {
  char buf[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return relative;
  std::string exe(buf, static_cast<size_t>(n));
  return exe.substr(0, exe.rfind('/') + 1) + relative;
}

// Flags that stand for one --set each; their errors name the flag.
struct Shorthand {
  const char* flag;
  const char* value_name;  // in --help
  const char* key;
  const char* help;
  std::string value;
};

int Fail(const aibo::Status& s) {
  std::fprintf(stderr, "aibo-teacher: %s\n", s.ToString().c_str());
  return s.code() == aibo::StatusCode::kInvalidArgument ? 2 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"aibo-teacher: a scripted person running the thesis's experiments"};
  app.require_subcommand(1);
  std::string scenario_path, name, out_dir = "experiments/results", baseline;
  std::vector<std::string> sets;
  Shorthand shorthands[] = {
      {"--learner", "KIND", "learner.kind", "td or baseline (sets learner.kind)", ""},
      {"--feedback-delay", "MS", "teacher.feedback_delay_ms",
       "MS between the judged step and the feedback (sets teacher.feedback_delay_ms; "
       "needs a finite world.speed)",
       ""},
      {"--wrong-feedback", "RATE", "teacher.wrong_feedback",
       "RATE of reversed final feedback, 0..1 (sets teacher.wrong_feedback)", ""},
  };
  RunOptions run;
  run.jobs = std::max(1u, std::thread::hardware_concurrency() / 2);
  run.binaries.aibod = BesideSelf(AIBO_TEACHER_AIBOD_REL);
  run.binaries.sim = BesideSelf(AIBO_TEACHER_SIM_REL);
  run.binaries.bridge = BesideSelf(AIBO_TEACHER_BRIDGE_REL);
  run.binaries.actions = BesideSelf(AIBO_TEACHER_ACTIONS_REL);
  bool no_progress = false;

  auto add_common = [&](CLI::App* c, bool with_overrides) {
    c->add_option("scenario", scenario_path, "scenario file (experiments/*.toml)")
        ->required();
    c->add_option("--name", name, "results file name (default: the scenario's name)");
    c->add_option("--out", out_dir, "results directory")->capture_default_str();
    c->add_option("--baseline", baseline,
                  "baseline results to compare with (default: SCENARIO-baseline)");
    if (with_overrides) {
      c->add_option("--set", sets, "override a scenario value: dotted.key=value");
      for (Shorthand& f : shorthands)
        c->add_option(f.flag, f.value, f.help)->type_name(f.value_name);
    }
  };
  CLI::App* run_cmd = app.add_subcommand("run", "run the scenario over many seeds");
  add_common(run_cmd, true);
  run_cmd->add_option("--seeds", run.seeds, "number of seeds")->capture_default_str();
  run_cmd->add_option("--first-seed", run.first_seed, "the first seed")
      ->capture_default_str();
  run_cmd->add_option("--jobs", run.jobs, "seeds run at once")->capture_default_str();
  run_cmd->add_option("--aibod", run.binaries.aibod, "aibod executable");
  run_cmd->add_option("--sim", run.binaries.sim, "aibo-sim executable");
  run_cmd->add_option("--bridge", run.binaries.bridge, "rcode-bridge executable");
  run_cmd->add_option("--actions", run.binaries.actions, "the bridge's action map");
  run_cmd->add_flag("--keep-logs", run.keep_logs, "keep every seed's logs and store");
  run_cmd
      ->add_option("--seed-retries", run.seed_retries,
                   "times a stalled seed is run again from its start")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  run_cmd->add_flag("--no-progress", no_progress, "no progress bar");
  CLI::App* report_cmd =
      app.add_subcommand("report", "rewrite the table and plot from the CSV");
  add_common(report_cmd, true);
  CLI::App* check_cmd =
      app.add_subcommand("check", "parse the scenario and print a summary");
  add_common(check_cmd, true);
  check_cmd->add_option("--aibod", run.binaries.aibod,
                        "aibod executable that checks the [learner]");
  CLI::App* compare_cmd = app.add_subcommand(
      "compare", "two runs' results side by side, with the difference per round");
  std::string compare_a, compare_b;
  compare_cmd->add_option("A", compare_a, "results: a path to NAME.csv, or NAME in --out")
      ->required();
  compare_cmd->add_option("B", compare_b, "results: a path to NAME.csv, or NAME in --out")
      ->required();
  compare_cmd->add_option("--out", out_dir, "results directory")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  if (compare_cmd->parsed()) {
    const std::string path_a = ResultsPath(compare_a, out_dir);
    const std::string path_b = ResultsPath(compare_b, out_dir);
    aibo::StatusOr<std::vector<RoundRow>> a = LoadResults(path_a);
    if (!a.ok()) return Fail(a.status().WithContext("compare A"));
    aibo::StatusOr<std::vector<RoundRow>> b = LoadResults(path_b);
    if (!b.ok()) return Fail(b.status().WithContext("compare B"));
    std::printf("%s", ComparisonTable(Compare(*a, *b), path_a, path_b).c_str());
    return 0;
  }

  std::vector<Override> overrides(sets.begin(), sets.end());
  for (const Shorthand& f : shorthands) {
    if (f.value.empty()) continue;
    overrides.emplace_back(std::string(f.key) + "=" + f.value,
                           std::string(f.flag) + " " + f.value);
  }
  aibo::StatusOr<Scenario> scenario = LoadScenario(scenario_path, overrides);
  if (!scenario.ok()) return Fail(scenario.status());
  if (name.empty()) name = DefaultResultName(*scenario);

  // aibod itself reads the [learner]: a value it refuses stops here, before
  // any seed starts a process.
  if (check_cmd->parsed() || run_cmd->parsed()) {
    aibo::Status s = CheckAibodConfig(*scenario, run.binaries.aibod);
    if (!s.ok()) return Fail(s);
  }
  if (check_cmd->parsed()) {
    std::printf(
        "%s: %s\n  learner %s, %zu actions, %zu rules, %d rounds, K = %d, %d episodes "
        "per seed\n",
        scenario->name.c_str(), scenario->title.c_str(), scenario->learner_kind.c_str(),
        scenario->actions.size(), scenario->behaviour.rules.size(),
        scenario->protocol.rounds, scenario->protocol.evaluation_episodes(),
        EpisodesPerSeed(*scenario));
    std::printf("%s", scenario->learner_toml.c_str());
    return 0;
  }
  if (report_cmd->parsed()) {
    aibo::Status s = WriteReports(*scenario, out_dir, name, baseline);
    if (!s.ok()) return Fail(s);
    std::printf("wrote %s/%s.md, .svg, .png\n", out_dir.c_str(), name.c_str());
    return 0;
  }
  // SIGINT / SIGTERM stop the run cleanly: every seed stops its processes.
  const sigset_t signals = aibo::BlockStopSignals();
  static std::atomic<bool> stop{false};
  std::thread([signals] {
    int sig = 0;
    sigwait(&signals, &sig);
    std::fprintf(stderr, "\naibo-teacher: signal %d, stopping\n", sig);
    stop = true;
  }).detach();
  run.stop = &stop;
  run.out_dir = out_dir;
  run.name = name;
  run.baseline = baseline;
  run.progress = !no_progress;
  aibo::Status s = RunScenario(*scenario, run);
  if (!s.ok()) return Fail(s);
  std::printf("wrote %s/%s.csv, .md, .svg, .png\n", out_dir.c_str(), name.c_str());
  return 0;
}
