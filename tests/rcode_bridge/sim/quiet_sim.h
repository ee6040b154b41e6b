// A noiseless simulated robot at max speed, its R-CODE server on a free port:
// the fixture the tests of the R-CODE server, the SimWorld service and the
// robot client run against.
#ifndef AIBO_TESTS_RCODE_BRIDGE_SIM_QUIET_SIM_H_
#define AIBO_TESTS_RCODE_BRIDGE_SIM_QUIET_SIM_H_

#include <gtest/gtest.h>

#include <memory>

#include "rcode_bridge/sim/rcode_server.h"
#include "rcode_bridge/sim/sim_control.h"
#include "tests/rcode_bridge/sim/rcode_test_client.h"

namespace aibo::testing {

class QuietSimTest : public ::testing::Test {
 protected:
  void SetUp() override {
    sim::WorldOptions o;
    o.noise = sim::NoiseOptions{}.Scaled(0.0);
    control_ = std::make_unique<sim::SimControl>(o, sim::SimControlOptions{.speed = 0.0});
    sim::RcodeServerOptions so;
    so.port = 0;
    StatusOr<std::unique_ptr<sim::RcodeServer>> server =
        sim::RcodeServer::Start(control_.get(), so);
    ASSERT_TRUE(server.ok()) << server.status().ToString();
    rcode_ = std::move(*server);
    ASSERT_NE(rcode_->port(), 0) << "the R-CODE server has no port";
  }

  // An R-CODE client past the banner, which ends in <ACK>.
  std::unique_ptr<RcodeTestClient> Connected() {
    auto c = std::make_unique<RcodeTestClient>();
    EXPECT_TRUE(c->Connect(rcode_->port()));
    const auto banner = c->ReadBanner();
    EXPECT_GE(banner.size(), 3u);
    EXPECT_EQ(banner.back(), "<ACK>");
    return c;
  }

  std::unique_ptr<sim::SimControl> control_;
  std::unique_ptr<sim::RcodeServer> rcode_;
};

}  // namespace aibo::testing

#endif  // AIBO_TESTS_RCODE_BRIDGE_SIM_QUIET_SIM_H_
