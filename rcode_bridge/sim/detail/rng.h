// The simulator's random numbers: the project's xoshiro256** (common/rng.h)
// with its own Gaussian and exponential, so a seed gives the same run on every
// standard library. Not thread-safe: one owner.
#ifndef AIBO_RCODE_BRIDGE_SIM_DETAIL_RNG_H_
#define AIBO_RCODE_BRIDGE_SIM_DETAIL_RNG_H_

#include <cmath>
#include <cstdint>

#include "common/rng.h"

namespace aibo::sim::detail {

// The project's Rng plus the distributions the world needs.
class Rng : public aibo::Rng {
 public:
  explicit Rng(uint64_t seed = 1) : aibo::Rng(seed) {}

  void Seed(uint64_t seed) {
    aibo::Rng::Seed(seed);
    has_spare_ = false;
  }

  using aibo::Rng::Uniform;
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }

  // Standard normal (Marsaglia's polar method).
  double Gaussian() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * Uniform() - 1.0;
      v = 2.0 * Uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double m = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * m;
    has_spare_ = true;
    return u * m;
  }

  // Exponential with the given mean.
  double Exponential(double mean) { return -mean * std::log(1.0 - Uniform()); }

 private:
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace aibo::sim::detail

#endif  // AIBO_RCODE_BRIDGE_SIM_DETAIL_RNG_H_
