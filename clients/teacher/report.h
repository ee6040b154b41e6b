// Results of a run: one CSV row per seed and round, the per-round summary
// with 95% intervals (pooled Wilson, and over seeds), the Markdown table in
// the thesis's Appendix-A form (ours vs baseline vs the thesis's published
// numbers) and the plot as SVG, rendered to PNG by rsvg-convert.
//
// Pure functions over values, except the file writers and RenderPng.
#ifndef AIBO_CLIENTS_TEACHER_REPORT_H_
#define AIBO_CLIENTS_TEACHER_REPORT_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"

namespace aibo::teacher {

struct RoundRow {
  uint64_t seed = 0;
  int round = 0;
  int successes = 0;    // evaluation episodes judged a success
  int evaluations = 0;  // K
  int episodes = 0;     // all episodes of the round (teaching, online, evaluation)
  int teaching_commands = 0;
  int feedback_given = 0;  // praise and scolding by the person
  int wrong_feedback = 0;  // of which reversed on purpose
  uint64_t remote_control_entries = 0;
  uint64_t positive_entries = 0;
  uint64_t negative_entries = 0;
  // Teaching episodes (the person drives) and those the judge counted a
  // success: how far imitating the person's own way would get (less where the
  // robot ended one itself at a final state it had learnt). 0 in results
  // written before they were counted.
  int demonstrations = 0;
  int demonstrations_succeeded = 0;
};

// Wilson score interval for x successes in n trials (z = 1.96). n = 0 gives
// [0, 1].
struct Interval {
  double low = 0, high = 1;
};
Interval Wilson(int successes, int trials, double z = 1.96);
// The same for a success rate over a possibly fractional number of trials
// (an effective sample size). REQUIRES: 0 <= rate <= 1.
Interval WilsonRate(double rate, double trials, double z = 1.96);

// One seed's evaluations in one round: they share a learner, so they are not
// independent trials, and seeds differ by more than the pooled Wilson
// interval allows when a seed's learner goes wrong as a whole.
struct SeedTrials {
  int successes = 0;
  int trials = 0;
};
// The design effect of the seeds: the variance of the pooled rate across
// seeds (the ratio estimator's, sum of (x_i - p m_i)^2 * N / ((N - 1) M^2))
// over the binomial p (1 - p) / M, held at 1 or more: seeds that happen to
// agree more than independent trials would do not make the interval narrower
// than Wilson's. 1 with fewer than two seeds or a rate of 0 or 1.
double DesignEffect(const std::vector<SeedTrials>& seeds);
// The 95% interval over seeds: the Wilson interval of the pooled rate at the
// effective sample size M / DesignEffect.
Interval SeedWilson(const std::vector<SeedTrials>& seeds, double z = 1.96);

std::string CsvHeader();
std::string ToCsv(const std::vector<RoundRow>& rows);
// Reads CsvHeader()'s columns, or the first eleven alone (results written
// before the demonstrations were counted; those read as 0).
// INVALID_ARGUMENT naming the line for a malformed row or header.
StatusOr<std::vector<RoundRow>> ParseCsv(const std::string& text,
                                         const std::string& origin);
// Reads and parses the results file at `path`: NOT_FOUND naming it when it
// cannot be read; INVALID_ARGUMENT naming it when it is not a results CSV
// (ParseCsv's errors) or holds no rows.
StatusOr<std::vector<RoundRow>> LoadResults(const std::string& path);

// Per round, pooled over seeds.
struct RoundSummary {
  int round = 0;
  int seeds = 0;
  int successes = 0;
  int trials = 0;
  double mean_successes = 0;  // per seed, out of K
  double rate = 0;
  Interval ci;       // pooled: every evaluation counted as independent
  Interval seed_ci;  // over seeds (SeedWilson); the plot draws this one
  double design_effect = 1;
};
std::vector<RoundSummary> Summarize(const std::vector<RoundRow>& rows);

struct ReportInput {
  std::string title;
  std::string name;
  int k = 5;  // evaluation episodes per round
  std::vector<RoundSummary> ours;
  std::string ours_label = "ours";
  std::optional<std::vector<RoundSummary>> baseline;
  std::vector<double> thesis;    // successes out of thesis_out_of, per round
  std::vector<double> explorer;  // AIBO Explorer, per round
  int thesis_out_of = 5;
  std::string note;  // under the table
};

std::string MarkdownReport(const ReportInput& in);
std::string SvgPlot(const ReportInput& in);

// A new directory $TMPDIR/<prefix>XXXXXX (/tmp without TMPDIR); INTERNAL
// naming it when it cannot be made.
StatusOr<std::string> MakeTempDir(const std::string& prefix);
// Writes text to path (replacing it). INTERNAL with the path on failure.
Status WriteFile(const std::string& path, const std::string& text);
StatusOr<std::string> ReadFile(const std::string& path);
// Renders svg to png with rsvg-convert; FAILED_PRECONDITION saying how to
// install it when it is missing.
Status RenderPng(const std::string& svg_path, const std::string& png_path);

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_REPORT_H_
