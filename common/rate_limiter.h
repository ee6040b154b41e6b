// RateLimiter: at most N log lines of one kind per interval, then one line
// saying how many were suppressed, so a fault that repeats every frame (a full
// disk, a read-only store) is seen without drowning the log.
//
// Usage, for each event:
//   const RateLimiter::Verdict v = limiter.Take(std::chrono::steady_clock::now());
//   if (v.suppressed > 0) log("... suppressed {} similar lines", v.suppressed);
//   if (v.log) log(the line);
// Not thread-safe: one owner (e.g. the brain's strand), or a lock around it.
#ifndef AIBO_COMMON_RATE_LIMITER_H_
#define AIBO_COMMON_RATE_LIMITER_H_

#include <chrono>
#include <cstdint>

namespace aibo {

class RateLimiter {
 public:
  using Clock = std::chrono::steady_clock;

  struct Verdict {
    bool log = false;         // this event's line may be written
    uint64_t suppressed = 0;  // lines held back since the last written one
  };

  // REQUIRES: per_interval >= 1, interval > 0.
  RateLimiter(int per_interval, Clock::duration interval)
      : per_interval_(per_interval), interval_(interval) {}

  // Counts one event at `now` (non-decreasing across calls). The first
  // per_interval events of each interval are logged; the rest are counted and
  // reported, once, with the first event logged after them.
  Verdict Take(Clock::time_point now) {
    if (!started_ || now - window_start_ >= interval_) {
      started_ = true;
      window_start_ = now;
      in_window_ = 0;
    }
    Verdict v;
    if (in_window_ < per_interval_) {
      ++in_window_;
      v.log = true;
      v.suppressed = suppressed_;
      suppressed_ = 0;
    } else {
      ++suppressed_;
    }
    return v;
  }

  // Lines held back and not yet reported.
  uint64_t pending() const { return suppressed_; }

 private:
  const int per_interval_;
  const Clock::duration interval_;
  bool started_ = false;
  Clock::time_point window_start_;
  int in_window_ = 0;
  uint64_t suppressed_ = 0;
};

}  // namespace aibo

#endif  // AIBO_COMMON_RATE_LIMITER_H_
