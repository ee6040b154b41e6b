// Compare: two runs' results side by side, round by round (`aibo-teacher
// compare A B`): each run's pooled success rate, the difference B - A of the
// mean per-seed success fractions and its 95% interval over seeds
// (seed_difference.h): Welch's, and the paired one as well when both runs ran
// the same seeds. A last interval holds for all the rounds compared at once
// (Bonferroni: each round's at 1 - 0.05 / rounds), since with five rounds at
// 95% each about one comparison in four shows a round outside by chance alone
// - also two runs of one configuration on the same seeds, which the real
// processes' timing makes differ. Rounds only one run has are left out, and
// the table says so.
//
// Pure functions over values.
#ifndef AIBO_CLIENTS_TEACHER_COMPARE_H_
#define AIBO_CLIENTS_TEACHER_COMPARE_H_

#include <optional>
#include <string>
#include <vector>

#include "clients/teacher/report.h"
#include "clients/teacher/seed_difference.h"

namespace aibo::teacher {

// Where a results argument points: itself when it ends in ".csv", else
// <out_dir>/<arg>.csv.
std::string ResultsPath(const std::string& arg, const std::string& out_dir);

struct RunShape {
  int seeds = 0;             // distinct seeds
  int rounds = 0;            // distinct rounds
  int k_min = 0, k_max = 0;  // evaluations per seed and round
};
RunShape ShapeOf(const std::vector<RoundRow>& rows);

struct RoundComparison {
  int round = 0;
  RoundSummary a, b;  // pooled over seeds (Summarize)
  SeedDifference welch;
  std::optional<SeedDifference> paired;  // when both ran the same seeds
  // The paired interval (Welch's when the seeds differ) at
  // Comparison::all_rounds_level.
  SeedDifference all_rounds;
};

struct Comparison {
  RunShape a, b;
  std::vector<RoundComparison> rounds;  // the rounds both runs have, in order
  std::vector<int> only_a, only_b;      // rounds left out
  // 1 - 0.05 / rounds.size(): the level at which every round's all_rounds
  // interval holds together with 95% confidence.
  double all_rounds_level = 0.95;
};

// Compares run b with run a. A seed row with no evaluations counts in the
// pooled rate but not among the seeds of the interval.
Comparison Compare(const std::vector<RoundRow>& a, const std::vector<RoundRow>& b);

// The comparison as a text table, the runs named by `name_a` and `name_b`.
std::string ComparisonTable(const Comparison& c, const std::string& name_a,
                            const std::string& name_b);

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_COMPARE_H_
