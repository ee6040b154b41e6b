// The difference between two runs' success rates in one round, with the seed
// as the unit: a seed's K evaluations share one learner, so they are not
// independent trials, but seeds are. Each run is a list of per-seed success
// fractions (successes / K); the difference is mean(B) - mean(A), and its
// interval (95% unless a level is given) is Welch's (unequal variances,
// Welch-Satterthwaite degrees of freedom) or, when both runs ran the same
// seeds, the paired t interval over the per-seed differences.
//
// Pure functions over values; thread-safe.
#ifndef AIBO_CLIENTS_TEACHER_SEED_DIFFERENCE_H_
#define AIBO_CLIENTS_TEACHER_SEED_DIFFERENCE_H_

#include <vector>

#include "clients/teacher/report.h"

namespace aibo::teacher {

struct SeedDifference {
  double difference = 0;  // mean(b) - mean(a)
  double standard_error = 0;
  double degrees_of_freedom = 0;
  // false when a run has fewer than two seeds (no variance to estimate):
  // then `ci` is left at its default and means nothing.
  bool has_interval = false;
  Interval ci;  // difference -/+ t((1 + level) / 2, df) * standard_error; may pass +-1
};

// Welch's interval for mean(b) - mean(a) at confidence `level`. When both runs
// have no spread (every seed the same fraction) the interval is the difference
// itself. REQUIRES: 0 < level < 1.
SeedDifference WelchDifference(const std::vector<double>& a, const std::vector<double>& b,
                               double level = 0.95);

// The paired t interval over b[i] - a[i] (n - 1 degrees of freedom) at `level`.
// REQUIRES: a.size() == b.size(), a[i] and b[i] from the same seed; 0 < level < 1.
SeedDifference PairedDifference(const std::vector<double>& a,
                                const std::vector<double>& b, double level = 0.95);

// The p-quantile of Student's t distribution with df > 0 degrees of freedom
// (fractional allowed), to about 1e-10. REQUIRES: 0 < p < 1.
double StudentTQuantile(double p, double df);

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_SEED_DIFFERENCE_H_
