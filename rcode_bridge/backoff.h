// Backoff: the reconnect policy of the bridge — exponential backoff with
// jitter, seeded so a run is reproducible.
//
// Delay n (n = 0, 1, ...) is base_n = min(max_delay, initial_delay *
// multiplier^n), then jittered uniformly within [base_n * (1 - jitter),
// base_n * (1 + jitter)] and clamped to [0, max_delay]. Reset() starts over
// (after a successful connection).
//
// RetryWithBackoff() runs an attempt until it succeeds, fails with a code that
// is not worth retrying, or runs out of attempts, sleeping through an injected
// function between tries, so tests run without real time.
//
// Thread-safety: not thread-safe; one owner.
#ifndef AIBO_RCODE_BRIDGE_BACKOFF_H_
#define AIBO_RCODE_BRIDGE_BACKOFF_H_

#include <chrono>
#include <cstdint>
#include <functional>
#include <random>

#include "common/status.h"

namespace aibo::rcode {

struct BackoffOptions {
  std::chrono::milliseconds initial_delay{200};
  std::chrono::milliseconds max_delay{30000};
  double multiplier = 2.0;  // >= 1
  double jitter = 0.2;      // fraction of the delay, in [0, 1]
  uint64_t seed = 1;
};

class Backoff {
 public:
  // Errors: INVALID_ARGUMENT for a non-positive initial delay, max_delay <
  // initial_delay, multiplier < 1 or jitter outside [0, 1] (or NaN).
  static StatusOr<Backoff> Create(BackoffOptions options);

  // The delay before the next attempt; advances the sequence.
  std::chrono::milliseconds NextDelay();
  // Back to the first delay (the jitter stream continues).
  void Reset() { attempt_ = 0; }
  // Delays handed out since construction or Reset().
  int attempt() const { return attempt_; }

 private:
  explicit Backoff(BackoffOptions options) : options_(options), rng_(options.seed) {}

  BackoffOptions options_;
  std::mt19937_64 rng_;
  int attempt_ = 0;
};

using SleepFn = std::function<void(std::chrono::milliseconds)>;

// Calls attempt() up to max_attempts times (>= 1), sleeping backoff's next
// delay between calls. Retries only UNAVAILABLE and DEADLINE_EXCEEDED.
// Returns the first ok or non-retryable status, else the last one.
Status RetryWithBackoff(Backoff& backoff, int max_attempts,
                        const std::function<Status()>& attempt, const SleepFn& sleep);

}  // namespace aibo::rcode

#endif  // AIBO_RCODE_BRIDGE_BACKOFF_H_
