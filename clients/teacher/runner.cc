#include "clients/teacher/runner.h"

#include <stdlib.h>
#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <vector>

#include "clients/teacher/report.h"
#include "common/mutex.h"
#include "common/thread_annotations.h"

namespace aibo::teacher {
namespace {

std::string Duration(double s) {
  char buf[32];
  const int t = static_cast<int>(s);
  std::snprintf(buf, sizeof buf, "%dm%02ds", t / 60, t % 60);
  return buf;
}

// The run's first seed failure, reported from the seeds' threads.
struct FirstError {
  Mutex mu;
  Status status GUARDED_BY(mu);
};

}  // namespace

std::string DefaultResultName(const Scenario& s) {
  return s.learner_kind == "baseline" ? s.name + "-baseline" : s.name;
}

Status WriteReports(const Scenario& s, const std::string& out_dir,
                    const std::string& name, const std::string& baseline) {
  const std::string base = out_dir + "/" + name;
  AIBO_ASSIGN_OR_RETURN(std::vector<RoundRow> rows, LoadResults(base + ".csv"));
  ReportInput in;
  const std::string baseline_name = baseline.empty() ? s.name + "-baseline" : baseline;
  const bool is_baseline = s.learner_kind == "baseline" || name == s.name + "-baseline";
  in.title = s.title;
  if (name != s.name && name != s.name + "-baseline") in.title += " [" + name + "]";
  in.name = name;
  in.k = s.protocol.evaluation_episodes();
  in.ours = Summarize(rows);
  if (is_baseline) {
    in.ours_label = "baseline";
  } else if (std::filesystem::exists(out_dir + "/" + baseline_name + ".csv")) {
    AIBO_ASSIGN_OR_RETURN(std::vector<RoundRow> brows,
                          LoadResults(out_dir + "/" + baseline_name + ".csv"));
    in.baseline = Summarize(brows);
  }
  in.thesis = s.thesis.ours;
  in.explorer = s.thesis.explorer;
  in.thesis_out_of = s.thesis.out_of;
  int feedback = 0, wrong = 0, commands = 0, shown = 0, shown_ok = 0;
  for (const RoundRow& r : rows) {
    feedback += r.feedback_given;
    wrong += r.wrong_feedback;
    commands += r.teaching_commands;
    shown += r.demonstrations;
    shown_ok += r.demonstrations_succeeded;
  }
  char note[512];
  std::snprintf(
      note, sizeof note,
      "Learner: %s. Teacher: %.0f%% wrong final feedback configured (%d of %d "
      "given were reversed), %d teaching commands over all seeds. Data: `%s.csv`.",
      is_baseline ? "preference baseline (AIBO Explorer stand-in)"
                  : "Q(lambda) with short-term memory",
      100 * s.teacher.wrong_feedback, wrong, feedback, commands, name.c_str());
  in.note = note;
  if (shown > 0) {
    // What imitating the person perfectly would reach, unless the robot cut
    // some demonstrations short by ending them at a final state it had learnt.
    const Interval ci = Wilson(shown_ok, shown);
    std::snprintf(
        note, sizeof note,
        " Teaching episodes succeeded in %.0f%% [%.0f%%, %.0f%%] (%d of %d; the "
        "person drives, though the robot may end one itself at a final state "
        "it learnt).",
        100.0 * shown_ok / shown, 100 * ci.low, 100 * ci.high, shown_ok, shown);
    in.note += note;
  }
  AIBO_RETURN_IF_ERROR(WriteFile(base + ".md", MarkdownReport(in)));
  AIBO_RETURN_IF_ERROR(WriteFile(base + ".svg", SvgPlot(in)));
  return RenderPng(base + ".svg", base + ".png");
}

Status RunScenario(const Scenario& s, const RunOptions& o) {
  if (o.seeds < 1) return InvalidArgumentError("--seeds must be >= 1");
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) return InternalError("cannot create '" + o.out_dir + "': " + ec.message());
  const std::string name = o.name.empty() ? DefaultResultName(s) : o.name;
  AIBO_ASSIGN_OR_RETURN(const std::string root, MakeTempDir("aibo-teacher-"));

  const int per_seed = EpisodesPerSeed(s);
  const int total = per_seed * o.seeds;
  std::atomic<int> episodes{0}, seeds_done{0}, next{0}, retries{0};
  std::atomic<bool> cancel{false};
  FirstError first_error;
  std::vector<SeedResult> results(o.seeds);
  const auto started = std::chrono::steady_clock::now();

  std::atomic<bool> finished{false};
  // A stop request reaches the seeds through their own cancel flag.
  std::thread watcher([&] {
    while (!finished.load()) {
      if (o.stop != nullptr && o.stop->load()) cancel = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  auto worker = [&] {
    for (int i = next++; i < o.seeds && !cancel.load(); i = next++) {
      SeedOptions so;
      so.scenario = &s;
      so.seed = o.first_seed + i;
      so.binaries = o.binaries;
      so.work_dir = root + "/seed-" + std::to_string(so.seed);
      int counted = 0;  // this attempt's episodes, taken back when it is retried
      so.on_episode = [&] {
        ++episodes;
        ++counted;
      };
      so.cancel = &cancel;
      StatusOr<SeedResult> r = o.run_seed ? o.run_seed(so) : RunSeed(so);
      for (int attempt = 1;
           !r.ok() && r.status().code() == StatusCode::kDeadlineExceeded &&
           attempt <= o.seed_retries && !cancel.load();
           ++attempt) {
        std::fprintf(
            stderr,
            "\nseed %llu stalled, run again from its start (logs kept in %s): %s\n",
            static_cast<unsigned long long>(so.seed), so.work_dir.c_str(),
            r.status().ToString().c_str());
        ++retries;
        episodes -= counted;
        counted = 0;
        so.work_dir = root + "/seed-" + std::to_string(so.seed) + "-retry" +
                      std::to_string(attempt);
        r = o.run_seed ? o.run_seed(so) : RunSeed(so);
      }
      if (!r.ok()) {
        MutexLock lock(&first_error.mu);
        // CANCELLED is this seed obeying the run's cancel flag only when the
        // flag was up: a stop request, or another seed failed first.
        const bool stopped = r.status().code() == StatusCode::kCancelled && cancel.load();
        if (first_error.status.ok() && !stopped) {
          first_error.status = r.status().WithContext("seed " + std::to_string(so.seed) +
                                                      ", logs in " + so.work_dir);
        }
        cancel = true;
        return;
      }
      results[i] = std::move(*r);
      if (!o.keep_logs) {
        std::error_code ignored;  // its own: seeds finish on several threads
        std::filesystem::remove_all(so.work_dir, ignored);
      }
      ++seeds_done;
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < std::max(1, std::min(o.jobs, o.seeds)); ++j)
    threads.emplace_back(worker);
  std::thread bar([&] {
    if (!o.progress) return;
    while (!finished.load()) {
      const int e = episodes.load();
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started)
              .count();
      const int width = 30;
      const int filled = total > 0 ? width * e / total : width;
      std::string b(filled, '#');
      b += std::string(width - filled, '.');
      const double eta = e > 0 ? elapsed * (total - e) / e : 0;
      std::fprintf(stderr, "\r%s [%s] %d/%d episodes, %d/%d seeds, %s elapsed, eta %s ",
                   name.c_str(), b.c_str(), e, total, seeds_done.load(), o.seeds,
                   Duration(elapsed).c_str(), Duration(eta).c_str());
      std::fflush(stderr);
      for (int t = 0; t < 10 && !finished.load(); ++t) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
    std::fprintf(stderr, "\n");
  });
  for (auto& t : threads) t.join();
  finished = true;
  bar.join();
  watcher.join();
  // A root no seed wrote to goes (remove takes only an empty directory); a
  // failed run keeps its seeds' logs, a kept run its stores.
  std::filesystem::remove(root, ec);
  // A stop (Ctrl-C reaches the seeds' processes too) explains any failure.
  if (o.stop != nullptr && o.stop->load()) {
    return CancelledError("stopped before all seeds ran (logs in " + root + ")");
  }
  {
    MutexLock lock(&first_error.mu);
    if (!first_error.status.ok()) return first_error.status;
  }
  if (seeds_done.load() != o.seeds) {
    return InternalError(std::to_string(seeds_done.load()) + " of " +
                         std::to_string(o.seeds) + " seeds completed (logs in " + root +
                         ")");
  }
  if (o.keep_logs) {
    std::fprintf(stderr, "%s: every seed's logs and store kept in %s\n", name.c_str(),
                 root.c_str());
  } else if (retries.load() > 0) {
    // The seeds that finished removed their own directories; what is left
    // is the stalled attempts' logs.
    std::fprintf(stderr, "%s: the stalled attempts' logs are kept in %s\n", name.c_str(),
                 root.c_str());
  } else {
    std::filesystem::remove_all(root, ec);
  }

  std::vector<RoundRow> rows;
  int late = 0, restated = 0, removed = 0, unmatched = 0, judged = 0, past = 0;
  uint64_t held = 0;
  for (const SeedResult& r : results) {
    rows.insert(rows.end(), r.rows.begin(), r.rows.end());
    late += r.late_feedback;
    restated += r.restated_feedback;
    held += r.held_actions;
    removed += r.endings_removed;
    unmatched += r.endings_unmatched;
    judged += r.endings_judged;
    past += r.endings_missed;
  }
  if (retries.load() > 0) {
    std::fprintf(stderr,
                 "%s: %d seed attempts stalled and were run again from their start\n",
                 name.c_str(), retries.load());
  }
  if (s.teacher.judge_endings) {
    std::fprintf(stderr,
                 "%s: the person judged %d endings the robot had reached itself (%d "
                 "more were past: the next episode had made a step)\n",
                 name.c_str(), judged, past);
  }
  if (s.teacher.remove_wrong_endings) {
    const std::string missed =
        unmatched > 0
            ? " (" + std::to_string(unmatched) + " more not found in the reward listing)"
            : "";
    std::fprintf(stderr,
                 "%s: the person deleted %d final entries the robot had wrongly ended "
                 "episodes at%s\n",
                 name.c_str(), removed, missed.c_str());
  }
  if (s.world.speed == 0) {
    std::fprintf(stderr,
                 "%s: lockstep: %llu of the robot's actions waited for the person to "
                 "judge the step before\n",
                 name.c_str(), static_cast<unsigned long long>(held));
  }
  if (late > 0) {
    std::fprintf(
        stderr,
        "%s: %d praise/scold reached a later step than the one judged (the robot "
        "had moved on)\n",
        name.c_str(), late);
  }
  if (restated > 0) {
    std::fprintf(stderr,
                 "%s: %d praise/scold reached the judged step in another state (a frame "
                 "after the step had changed what the robot sensed)\n",
                 name.c_str(), restated);
  }
  AIBO_RETURN_IF_ERROR(WriteFile(o.out_dir + "/" + name + ".csv", ToCsv(rows)));
  AIBO_RETURN_IF_ERROR(WriteReports(s, o.out_dir, name, o.baseline));
  // A baseline run also completes the table of the run it is compared with.
  if (name == s.name + "-baseline" &&
      std::filesystem::exists(o.out_dir + "/" + s.name + ".csv")) {
    Scenario ours = s;  // that run was our learner's
    ours.learner_kind = "td";
    AIBO_RETURN_IF_ERROR(WriteReports(ours, o.out_dir, s.name));
  }
  return Status::Ok();
}

}  // namespace aibo::teacher
