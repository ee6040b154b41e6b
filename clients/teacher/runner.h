// Runner: a scenario over many seeds, in parallel where the cores allow, with
// a progress bar on stderr; then the results written as
// <out>/<name>.csv, .md, .svg and .png (see report.h).
#ifndef AIBO_CLIENTS_TEACHER_RUNNER_H_
#define AIBO_CLIENTS_TEACHER_RUNNER_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "clients/teacher/scenario.h"
#include "clients/teacher/session.h"
#include "common/status.h"

namespace aibo::teacher {

struct RunOptions {
  int seeds = 20;
  uint64_t first_seed = 1;
  int jobs = 1;
  std::string out_dir = "experiments/results";
  std::string name;      // results file name; empty: the scenario's (+"-baseline")
  std::string baseline;  // baseline results to compare with; empty: <scenario>-baseline
  Binaries binaries;
  bool keep_logs = false;
  bool progress = true;
  // A seed that fails DEADLINE_EXCEEDED (a process stopped answering or sending
  // frames in time: a stall, which a loaded machine makes likely) is run again
  // from its start in a fresh directory, up to this many times; the stalled
  // attempt's logs are kept and the run says how many seeds it retried. Any
  // other failure (UNAVAILABLE: a process exited), or a stall past the
  // retries, fails the run as before.
  int seed_retries = 2;
  // Set from another thread (a signal) to stop: the seeds running stop their
  // processes and the run returns CANCELLED. Not owned; may be null.
  const std::atomic<bool>* stop = nullptr;
  // Runs one seed; empty: RunSeed (session.h). Tests swap it.
  std::function<StatusOr<SeedResult>(const SeedOptions&)> run_seed;
};

// Runs every seed, then writes the CSV and the reports. The first failing
// seed (after its retries, see RunOptions::seed_retries) stops the others; its error
// names the seed and where its logs are (kept then). A seed that returns CANCELLED while
// the run was not stopping it (a call cancelled under it) has failed too. Nothing is
// written unless every seed completed.
Status RunScenario(const Scenario& scenario, const RunOptions& options);

// (Re)writes <out>/<name>.md, .svg and .png from <name>.csv and, when present,
// the baseline's <baseline>.csv (empty `baseline`: <scenario>-baseline), so a
// variant (e.g. another ball placement) is shown beside the baseline run under
// the same conditions. A scenario whose learner is the baseline is labelled so.
Status WriteReports(const Scenario& scenario, const std::string& out_dir,
                    const std::string& name, const std::string& baseline = "");

// The file name a run of `scenario` writes by default.
std::string DefaultResultName(const Scenario& scenario);

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_RUNNER_H_
