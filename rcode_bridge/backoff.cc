#include "rcode_bridge/backoff.h"

#include <algorithm>
#include <cmath>

namespace aibo::rcode {

StatusOr<Backoff> Backoff::Create(BackoffOptions options) {
  if (options.initial_delay.count() <= 0) {
    return InvalidArgumentError("backoff initial_delay must be > 0");
  }
  if (options.max_delay < options.initial_delay) {
    return InvalidArgumentError("backoff max_delay must be >= initial_delay");
  }
  if (!(options.multiplier >= 1.0) || !std::isfinite(options.multiplier)) {
    return InvalidArgumentError("backoff multiplier must be >= 1");
  }
  if (!(options.jitter >= 0.0 && options.jitter <= 1.0)) {
    return InvalidArgumentError("backoff jitter must be in [0, 1]");
  }
  return Backoff(options);
}

std::chrono::milliseconds Backoff::NextDelay() {
  const double max = static_cast<double>(options_.max_delay.count());
  const double base =
      std::min(max, static_cast<double>(options_.initial_delay.count()) *
                        std::pow(options_.multiplier, static_cast<double>(attempt_)));
  ++attempt_;  // pow() overflowing to inf is capped by min() above
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double jittered = base * (1.0 + options_.jitter * unit(rng_));
  return std::chrono::milliseconds(std::llround(std::clamp(jittered, 0.0, max)));
}

Status RetryWithBackoff(Backoff& backoff, int max_attempts,
                        const std::function<Status()>& attempt, const SleepFn& sleep) {
  Status last;
  for (int i = 0; i < std::max(1, max_attempts); ++i) {
    if (i > 0) sleep(backoff.NextDelay());
    last = attempt();
    if (last.ok()) return last;
    if (last.code() != StatusCode::kUnavailable &&
        last.code() != StatusCode::kDeadlineExceeded) {
      return last;
    }
  }
  return last;
}

}  // namespace aibo::rcode
