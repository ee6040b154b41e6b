#include "clients/teacher/seed_difference.h"

#include <cmath>

namespace aibo::teacher {
namespace {

// The regularized incomplete beta function I_x(a, b), by its continued
// fraction (modified Lentz), turned round where that converges slowly.
double IncompleteBeta(double x, double a, double b) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  if (x > (a + 1) / (a + b + 2)) return 1 - IncompleteBeta(1 - x, b, a);
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                                a * std::log(x) + b * std::log1p(-x)) /
                       a;
  constexpr double kTiny = 1e-300;
  double c = 1, d = 1 - (a + b) * x / (a + 1);
  if (std::fabs(d) < kTiny) d = kTiny;
  d = 1 / d;
  double f = d;
  for (int m = 1; m <= 300; ++m) {
    for (int odd = 0; odd < 2; ++odd) {
      const double num =
          odd == 0 ? m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
                   : -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1));
      d = 1 + num * d;
      if (std::fabs(d) < kTiny) d = kTiny;
      c = 1 + num / c;
      if (std::fabs(c) < kTiny) c = kTiny;
      d = 1 / d;
      f *= c * d;
    }
    if (std::fabs(c * d - 1) < 1e-15) break;
  }
  return front * f;
}

// P(T <= t) for Student's t with df degrees of freedom.
double StudentTCdf(double t, double df) {
  const double tail = 0.5 * IncompleteBeta(df / (df + t * t), df / 2, 0.5);
  return t >= 0 ? 1 - tail : tail;
}

struct MeanVariance {
  double mean = 0, variance = 0;  // the sample variance (n - 1)
};
MeanVariance Moments(const std::vector<double>& x) {
  MeanVariance m;
  for (double v : x) m.mean += v;
  m.mean /= static_cast<double>(x.size());
  for (double v : x) m.variance += (v - m.mean) * (v - m.mean);
  if (x.size() > 1) m.variance /= static_cast<double>(x.size() - 1);
  return m;
}

void SetInterval(double level, SeedDifference* d) {
  d->has_interval = true;
  if (d->standard_error == 0) {
    d->ci = {d->difference, d->difference};
    return;
  }
  const double half =
      StudentTQuantile((1 + level) / 2, d->degrees_of_freedom) * d->standard_error;
  d->ci = {d->difference - half, d->difference + half};
}

}  // namespace

double StudentTQuantile(double p, double df) {
  if (p < 0.5) return -StudentTQuantile(1 - p, df);
  double lo = 0, hi = 1;
  while (StudentTCdf(hi, df) < p && hi < 1e12) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = (lo + hi) / 2;
    (StudentTCdf(mid, df) < p ? lo : hi) = mid;
  }
  return (lo + hi) / 2;
}

SeedDifference WelchDifference(const std::vector<double>& a, const std::vector<double>& b,
                               double level) {
  SeedDifference d;
  if (a.empty() || b.empty()) return d;
  const MeanVariance ma = Moments(a), mb = Moments(b);
  d.difference = mb.mean - ma.mean;
  if (a.size() < 2 || b.size() < 2) return d;
  const double va = ma.variance / static_cast<double>(a.size());
  const double vb = mb.variance / static_cast<double>(b.size());
  d.standard_error = std::sqrt(va + vb);
  if (va + vb > 0) {
    d.degrees_of_freedom = (va + vb) * (va + vb) /
                           (va * va / static_cast<double>(a.size() - 1) +
                            vb * vb / static_cast<double>(b.size() - 1));
  }
  SetInterval(level, &d);
  return d;
}

SeedDifference PairedDifference(const std::vector<double>& a,
                                const std::vector<double>& b, double level) {
  std::vector<double> diff(a.size());
  for (size_t i = 0; i < a.size(); ++i) diff[i] = b[i] - a[i];
  SeedDifference d;
  if (diff.empty()) return d;
  const MeanVariance m = Moments(diff);
  d.difference = m.mean;
  if (diff.size() < 2) return d;
  d.standard_error = std::sqrt(m.variance / static_cast<double>(diff.size()));
  d.degrees_of_freedom = static_cast<double>(diff.size() - 1);
  SetInterval(level, &d);
  return d;
}

}  // namespace aibo::teacher
