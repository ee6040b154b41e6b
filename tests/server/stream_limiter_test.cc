#include "server/detail/stream_limiter.h"

#include <gtest/gtest.h>

#include <optional>
#include <utility>
#include <vector>

namespace aibo::server::detail {
namespace {

TEST(ServerStreamLimiterTest, APeerIsItsAddressWithoutThePort) {
  EXPECT_EQ(PeerHost("ipv4:127.0.0.1:4711"), "ipv4:127.0.0.1");
  EXPECT_EQ(PeerHost("ipv6:[::1]:4711"), "ipv6:[::1]");
  EXPECT_EQ(PeerHost("unix:/run/aibod.sock"), "unix:/run/aibod.sock");
  EXPECT_EQ(PeerHost("ipv4:"), "ipv4:");
}

TEST(ServerStreamLimiterTest, PlacesArePerPeerAndInTotalAndComeBackWhenReleased) {
  StreamLimiter limiter(2, 3);
  std::vector<StreamLimiter::Slot> held;
  for (const char* peer : {"ipv4:10.0.0.1:1", "ipv4:10.0.0.1:2"}) {
    StatusOr<StreamLimiter::Slot> s = limiter.Acquire(peer);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    held.push_back(std::move(*s));
  }
  // A third stream from the same address, whatever its port.
  StatusOr<StreamLimiter::Slot> refused = limiter.Acquire("ipv4:10.0.0.1:3");
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(refused.status().message().find("limits.max_streams_per_peer"),
            std::string::npos);
  // Another address may, up to the total.
  StatusOr<StreamLimiter::Slot> other = limiter.Acquire("ipv4:10.0.0.2:1");
  ASSERT_TRUE(other.ok());
  StatusOr<StreamLimiter::Slot> full = limiter.Acquire("ipv4:10.0.0.3:1");
  ASSERT_FALSE(full.ok());
  EXPECT_NE(full.status().message().find("limits.max_streams"), std::string::npos);
  // A released place (also through a moved-from slot) is free again, once.
  std::optional<StreamLimiter::Slot> moved(std::move(held[0]));
  held.erase(held.begin());
  moved.reset();
  EXPECT_TRUE(limiter.Acquire("ipv4:10.0.0.1:4").ok());
  StatusOr<StreamLimiter::Slot> again = limiter.Acquire("ipv4:10.0.0.1:5");
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(limiter.Acquire("ipv4:10.0.0.1:6").ok());
}

}  // namespace
}  // namespace aibo::server::detail
