#include "bench/soak/report.h"

#include <algorithm>
#include <cstdio>

#include "bench/bench_process.h"

namespace aibo::soak {

using aibo::bench::Percentile;

bool Report(const Options& o, const SoakOutcome& r) {
  bool ok = !r.failed_early && r.alive && r.mode_problem.empty();
  std::printf("load average after: %s\n\n", r.load_after.c_str());
  std::printf("memory (VmRSS, MiB) and open descriptors, %zu samples every %.0f s\n",
              r.samples.size(), o.sample_s);
  std::printf("%-13s %8s %8s %8s %8s %8s %7s | %5s %5s %5s %5s %5s\n", "process", "idle",
              "start", "peak", "end", "after", "growth", "idle", "start", "peak", "end",
              "after");
  for (size_t p = 0; p < r.names.size(); ++p) {
    long peak = 0;
    int peak_fds = 0;
    for (size_t i = r.start_mark; i <= r.end_mark && i < r.samples.size(); ++i) {
      peak = std::max(peak, r.samples[i].rss_kib[p]);
      peak_fds = std::max(peak_fds, r.samples[i].fds[p]);
    }
    const long start = r.samples[r.start_mark].rss_kib[p],
               end = r.samples[r.end_mark].rss_kib[p];
    const double growth = start > 0 ? 100.0 * (end - start) / start : 0;
    const bool grew = o.timing_targets && growth >= 5.0;
    if (grew) ok = false;
    std::printf("%-13s %8.1f %8.1f %8.1f %8.1f %8.1f %6.1f%%%s | %5d %5d %5d %5d %5d\n",
                r.names[p].c_str(), Mib(r.samples[r.idle_mark].rss_kib[p]), Mib(start),
                Mib(peak), Mib(end), Mib(r.samples[r.after_mark].rss_kib[p]), growth,
                grew ? "!" : "", r.samples[r.idle_mark].fds[p],
                r.samples[r.start_mark].fds[p], peak_fds, r.samples[r.end_mark].fds[p],
                r.samples[r.after_mark].fds[p]);
  }
  std::printf("(start: %s at %.0f s; end at %.0f s; growth = end / start - 1)\n",
              r.samples[r.start_mark].mark.c_str(), r.samples[r.start_mark].t_s,
              r.samples[r.end_mark].t_s);
  std::printf(
      "learner from start to end: %llu -> %llu states in the table, %llu -> "
      "%llu steps, episode %llu -> %llu\n",
      (unsigned long long)r.learner_start.table_states(),
      (unsigned long long)r.learner_end.table_states(),
      (unsigned long long)r.learner_start.steps_total(),
      (unsigned long long)r.learner_end.steps_total(),
      (unsigned long long)r.learner_start.episode(),
      (unsigned long long)r.learner_end.episode());

  const LatencyProbe::Samples& idle = r.idle;
  const LatencyProbe::Samples& soak = r.soak;
  std::printf(
      "\nframe -> command (ms): aibod's frame event to its ActionChosen "
      "(in aibod) and to that event reaching a subscriber (delivered)\n");
  for (const auto& [label, s] :
       {std::pair<const char*, const LatencyProbe::Samples&>{"idle", idle},
        std::pair<const char*, const LatencyProbe::Samples&>{"soak", soak}}) {
    std::printf(
        "%-5s %6zu samples  in aibod p50 %.3f p99 %.3f max %.3f  |  delivered "
        "p50 %.3f p99 %.3f max %.3f\n",
        label, s.delivered_ms.size(), Percentile(s.in_aibod_ms, 0.5),
        Percentile(s.in_aibod_ms, 0.99), Percentile(s.in_aibod_ms, 1.0),
        Percentile(s.delivered_ms, 0.5), Percentile(s.delivered_ms, 0.99),
        Percentile(s.delivered_ms, 1.0));
  }
  // The target is aibod's own frame -> command (its step_latency histogram's
  // span); delivered adds this process's 51 reader threads on the same cores.
  const double p99_idle = Percentile(idle.in_aibod_ms, 0.99);
  const double p99_soak = Percentile(soak.in_aibod_ms, 0.99);
  const double ratio = p99_idle > 0 ? p99_soak / p99_idle : 0;
  const double delivered_ratio = Percentile(soak.delivered_ms, 0.99) /
                                 std::max(1e-9, Percentile(idle.delivered_ms, 0.99));
  std::printf("p99 soak / idle: in aibod %.2fx, delivered %.2fx\n", ratio,
              delivered_ratio);
  if (o.timing_targets &&
      (idle.in_aibod_ms.empty() || soak.in_aibod_ms.empty() || ratio > 2.0)) {
    ok = false;
  }

  const Teleop::Stats& t = r.teleop;
  std::printf(
      "\nteleop: %llu messages (%llu ticks late), %llu commands sent: %llu queued, %llu "
      "acknowledged, %llu executed, %llu refused, %llu lost; %llu judgements, %llu "
      "answered; %llu policy actions between\n",
      (unsigned long long)t.messages, (unsigned long long)t.late_ticks,
      (unsigned long long)t.sent, (unsigned long long)t.queued,
      (unsigned long long)t.acknowledged, (unsigned long long)t.executed,
      (unsigned long long)t.refused, (unsigned long long)t.lost,
      (unsigned long long)t.judgements, (unsigned long long)t.judged,
      (unsigned long long)t.policy_actions);
  for (const std::string& why : t.lost_why) std::printf("  lost %s\n", why.c_str());
  for (const auto& [why, n] : t.refusals)
    std::printf("  refused x%d: %s\n", n, why.c_str());
  if (!t.ended.empty()) std::printf("  the teleop stream ended: %s\n", t.ended.c_str());
  if (t.lost > 0 || t.executed == 0 || !t.ended.empty()) ok = false;

  std::printf("dreams: %d, %d installed\n", r.dreams, r.dreams_installed);
  for (const std::string& p : r.dream_problems)
    std::printf("  not installed: %s\n", p.c_str());
  if (!r.mode_problem.empty())
    std::printf("  mode change refused: %s\n", r.mode_problem.c_str());
  if (o.dreams && r.dreams_installed == 0) ok = false;
  for (const auto& [what, f] : r.faults)
    std::printf("aibod fault %s x%d, first: %s\n", what.c_str(), f.first,
                f.second.c_str());

  uint64_t unreported = 0;
  std::printf("\nevents per subscriber (received/dropped; s = slow reader):\n");
  for (size_t i = 0; i < r.subscribers.size(); ++i) {
    const Subscriber::Figures& f = r.subscribers[i];
    unreported += f.unreported;
    std::printf("%2zu%s %7llu/%-6llu%s", i, f.slow ? "s" : " ",
                (unsigned long long)f.received, (unsigned long long)f.dropped,
                i % 5 == 4 ? "\n" : "  ");
  }
  if (r.subscribers.size() % 5 != 0) std::printf("\n");
  for (size_t i = 0; i < r.subscribers.size(); ++i) {
    if (!r.subscribers[i].ended.empty())
      std::printf("subscriber %zu ended early: %s\n", i, r.subscribers[i].ended.c_str());
  }
  std::printf("sequence gaps not reported as dropped: %llu\n",
              (unsigned long long)unreported);
  if (unreported > 0) ok = false;

  for (size_t i = 0; i < r.exit_codes.size(); ++i) {
    if (r.exit_codes[i] != 0) {
      std::printf("%s exited %d\n",
                  (i == 0   ? "rcode-bridge"
                   : i == 1 ? "aibod"
                            : "aibo-sim"),
                  r.exit_codes[i]);
      ok = false;
    }
  }
  if (!r.alive)
    std::printf("a process died during the soak (logs in %s)\n", r.dir.c_str());
  if (r.interrupted) {
    std::printf("interrupted: the subscribers cover the soak up to the signal\n");
    ok = false;
  }
  std::printf("\n%s: commands lost %llu (target 0)", ok ? "PASS" : "FAIL",
              (unsigned long long)t.lost);
  if (o.timing_targets)
    std::printf(", RSS growth < 5%%, p99 in aibod %.2fx idle (target <= 2x)", ratio);
  std::printf("\n");
  return ok;
}

}  // namespace aibo::soak
