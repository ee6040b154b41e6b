#include "rcode_bridge/backoff.h"

#include <gtest/gtest.h>

#include <vector>

namespace aibo::rcode {
namespace {

using std::chrono::milliseconds;

Backoff Make(BackoffOptions o) {
  auto b = Backoff::Create(o);
  EXPECT_TRUE(b.ok()) << b.status().ToString();
  return *b;
}

TEST(BackoffTest, DelaysGrowWithinJitterBoundsAndCap) {
  BackoffOptions o{.initial_delay = milliseconds(100),
                   .max_delay = milliseconds(2000),
                   .multiplier = 2.0,
                   .jitter = 0.25,
                   .seed = 7};
  Backoff b = Make(o);
  double base = 100;
  for (int i = 0; i < 12; ++i) {
    const auto d = b.NextDelay().count();
    const double capped = std::min(base, 2000.0);
    EXPECT_GE(d, static_cast<long>(capped * 0.75) - 1) << "attempt " << i;
    EXPECT_LE(d, std::min(2000L, static_cast<long>(capped * 1.25) + 1))
        << "attempt " << i;
    base *= 2;
  }
  EXPECT_EQ(b.attempt(), 12);
  b.Reset();
  const auto first = b.NextDelay().count();
  EXPECT_GE(first, 74);
  EXPECT_LE(first, 126);
}

TEST(BackoffTest, SameSeedSameSequenceAndNoJitterIsExact) {
  BackoffOptions o{.initial_delay = milliseconds(50),
                   .max_delay = milliseconds(10000),
                   .multiplier = 3.0,
                   .jitter = 0.5,
                   .seed = 42};
  Backoff a = Make(o), b = Make(o);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(a.NextDelay(), b.NextDelay());

  o.jitter = 0.0;
  Backoff exact = Make(o);
  const std::vector<long> want = {50, 150, 450, 1350, 4050, 10000, 10000};
  for (long w : want) EXPECT_EQ(exact.NextDelay().count(), w);
}

TEST(BackoffTest, RejectsBadOptions) {
  EXPECT_FALSE(Backoff::Create({.initial_delay = milliseconds(0)}).ok());
  EXPECT_FALSE(
      Backoff::Create({.initial_delay = milliseconds(10), .max_delay = milliseconds(5)})
          .ok());
  EXPECT_FALSE(Backoff::Create({.multiplier = 0.5}).ok());
  EXPECT_FALSE(Backoff::Create({.jitter = 1.5}).ok());
}

TEST(BackoffTest, RetryStopsOnSuccessOrPermanentErrorAndSleepsBetween) {
  Backoff b = Make(
      {.initial_delay = milliseconds(10), .max_delay = milliseconds(100), .jitter = 0.0});
  std::vector<long> slept;
  int calls = 0;
  const Status s = RetryWithBackoff(
      b, 10, [&] { return ++calls < 4 ? UnavailableError("refused") : Status::Ok(); },
      [&](milliseconds d) { slept.push_back(d.count()); });
  EXPECT_TRUE(s.ok());
  EXPECT_EQ(calls, 4);
  EXPECT_EQ(slept, (std::vector<long>{10, 20, 40}));

  calls = 0;
  const Status perm = RetryWithBackoff(
      b, 10,
      [&] {
        ++calls;
        return InvalidArgumentError("bad");
      },
      [](milliseconds) {});
  EXPECT_EQ(perm.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(calls, 1);

  calls = 0;
  const Status gave_up = RetryWithBackoff(
      b, 3,
      [&] {
        ++calls;
        return UnavailableError("down");
      },
      [](milliseconds) {});
  EXPECT_EQ(gave_up.code(), StatusCode::kUnavailable);
  EXPECT_EQ(calls, 3);
}

}  // namespace
}  // namespace aibo::rcode
