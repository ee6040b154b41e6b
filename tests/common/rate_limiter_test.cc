#include "common/rate_limiter.h"

#include <gtest/gtest.h>

namespace aibo {
namespace {

using std::chrono::milliseconds;

TEST(RateLimiterTest, NPerIntervalThenOneLineSayingHowManyWereSuppressed) {
  RateLimiter limiter(3, milliseconds(1000));
  const RateLimiter::Clock::time_point t0{};
  int logged = 0;
  for (int i = 0; i < 100; ++i) {
    const RateLimiter::Verdict v = limiter.Take(t0 + milliseconds(i));
    if (v.log) ++logged;
    EXPECT_EQ(v.suppressed, 0u);
  }
  EXPECT_EQ(logged, 3);
  EXPECT_EQ(limiter.pending(), 97u);
  // The next interval's first line carries the count, once.
  const RateLimiter::Verdict next = limiter.Take(t0 + milliseconds(1000));
  EXPECT_TRUE(next.log);
  EXPECT_EQ(next.suppressed, 97u);
  const RateLimiter::Verdict after = limiter.Take(t0 + milliseconds(1001));
  EXPECT_TRUE(after.log);
  EXPECT_EQ(after.suppressed, 0u);
  EXPECT_EQ(limiter.pending(), 0u);
}

TEST(RateLimiterTest, QuietEventsAreAllLogged) {
  RateLimiter limiter(1, milliseconds(10));
  const RateLimiter::Clock::time_point t0{};
  for (int i = 0; i < 5; ++i) {
    const RateLimiter::Verdict v = limiter.Take(t0 + milliseconds(20 * i));
    EXPECT_TRUE(v.log);
    EXPECT_EQ(v.suppressed, 0u);
  }
}

}  // namespace
}  // namespace aibo
