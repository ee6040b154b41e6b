#include "rcode_bridge/sim/rcode_server.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "tests/rcode_bridge/sim/quiet_sim.h"
#include "tests/rcode_bridge/sim/rcode_test_client.h"

namespace aibo::sim {
namespace {

using aibo::testing::RcodeTestClient;

class RcodeServerTest : public aibo::testing::QuietSimTest {};

TEST_F(RcodeServerTest, BannerEndsWithReadyThenAck) {
  RcodeTestClient c;
  ASSERT_TRUE(c.Connect(rcode_->port()));
  const auto banner = c.ReadBanner();
  ASSERT_GE(banner.size(), 3u);
  EXPECT_EQ(banner[banner.size() - 2], "<READY>");
  EXPECT_EQ(banner.back(), "<ACK>");
}

TEST_F(RcodeServerTest, EchoesEveryLineWithCrLf) {
  auto c = Connected();
  c->Send("// hello\r\nJUNK LINE?\n");
  EXPECT_EQ(c->NextText(), "// hello");
  EXPECT_EQ(c->NextText(), "JUNK LINE?");
  EXPECT_EQ(c->NextText(), "ERROR: [JUNK] is not defined.");
}

TEST_F(RcodeServerTest, ExactBytesOfBannerEchoAndValue) {
  RcodeTestClient raw;
  ASSERT_TRUE(raw.Connect(rcode_->port()));
  const std::string banner = raw.ReadRawUntil("\x06");
  EXPECT_TRUE(banner.ends_with("\r\n<READY>\r\n\x06")) << banner;
  raw.SendLine("GET:Hour");  // LF only: the echo is "as sent" but ends in CRLF
  EXPECT_EQ(raw.ReadRawUntil("14\r\n"), "GET:Hour\r\n14\r\n");
  raw.Send("GET:Wait\r\n");
  EXPECT_EQ(raw.ReadRawUntil("0\r\n"), "GET:Wait\r\n0\r\n");
}

TEST_F(RcodeServerTest, GetAndPrintFiveValues) {
  auto c = Connected();
  EXPECT_EQ(c->Query("GET:Wait"), "0");
  EXPECT_EQ(c->Command("PLAY:ACTION:MOVE_HEAD:-45:-20"), "");
  EXPECT_EQ(c->Query("PRINT:\"%d %d %d %d %x\":Head_Pan:Head_Tilt:Wait:Hour:255"),
            "-45 -20 0 14 ff");
}

TEST_F(RcodeServerTest, UnknownActionIsAnError) {
  auto c = Connected();
  c->SendLine("PLAY:ACTION:FLY");
  EXPECT_EQ(c->NextText(), "PLAY:ACTION:FLY");
  const auto e = c->Next();
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->kind, rcode::EventKind::kError);
  EXPECT_EQ(e->ErrorMessage(), "[FLY] is not defined.");
}

TEST_F(RcodeServerTest, OverlongLineIsAnErrorAndTheSessionGoesOn) {
  auto c = Connected();
  c->SendLine(std::string(126, 'A'));  // 127 bytes with the newline: fine
  EXPECT_EQ(c->NextText(), std::string(126, 'A'));
  // The error quotes at most 64 bytes of it.
  EXPECT_EQ(c->NextText(), "ERROR: [" + std::string(64, 'A') + "...] is not defined.");
  c->SendLine("GET:" + std::string(200, 'W'));
  EXPECT_EQ(c->NextText(), "ERROR: line too long (at most 127 bytes with the newline)");
  EXPECT_EQ(c->Query("GET:Wait"), "0");
}

TEST_F(RcodeServerTest, LinesSplitAcrossWritesAndControlBytesFromTheClient) {
  auto c = Connected();
  c->Send("GE");
  c->Send("T:Wa");
  c->Send("\x06it\r");
  c->Send("\n");
  EXPECT_EQ(c->NextText(), "GET:Wait");
  EXPECT_EQ(c->NextText(), "0");
  c->Send("GET:\x01Wait\n");
  EXPECT_EQ(c->NextText(), "ERROR: line holds control characters");
}

TEST_F(RcodeServerTest, BreakCommandsAnswerAck) {
  auto c = Connected();
  for (const char* b : {"!", "!!", "!!!"}) {
    c->SendLine(b);
    EXPECT_EQ(c->NextText(), b);
    EXPECT_EQ(c->NextText(), "<ACK>");
  }
}

TEST_F(RcodeServerTest, SecondClientIsRefusedPolitely) {
  auto first = Connected();
  RcodeTestClient second;
  ASSERT_TRUE(second.Connect(rcode_->port()));
  const auto e = second.Next();
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->kind, rcode::EventKind::kError);
  EXPECT_EQ(e->ErrorMessage(), "busy, another client is connected");
  EXPECT_FALSE(second.Next().has_value());
  EXPECT_TRUE(second.closed());
  EXPECT_EQ(first->Query("GET:Wait"), "0");  // the first is unharmed
}

TEST_F(RcodeServerTest, DissClosesAndTheNextClientIsWelcome) {
  auto c = Connected();
  c->SendLine("@DISS");
  EXPECT_EQ(c->NextText(), "@DISS");
  EXPECT_FALSE(c->Next().has_value());
  EXPECT_TRUE(c->closed());
  auto next = Connected();
  EXPECT_EQ(next->Query("GET:Wait"), "0");
}

TEST_F(RcodeServerTest, ClientClosingMidLineFreesTheRobot) {
  {
    auto c = Connected();
    c->Send("PLAY:ACTION:SI");
  }
  // The server notices the close asynchronously; retry briefly.
  for (int attempt = 0; attempt < 50; ++attempt) {
    RcodeTestClient c;
    ASSERT_TRUE(c.Connect(rcode_->port()));
    if (c.NextText() != "ERROR: busy, another client is connected") {
      EXPECT_EQ(control_->WithWorld([](World& w) { return w.pending_actions(); }), 0);
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  FAIL() << "the server still thinks the closed client is connected";
}

TEST_F(RcodeServerTest, ActionsRunInTheWorldTheServerShares) {
  auto c = Connected();
  EXPECT_EQ(c->Command("PLAY:ACTION:WALK:0:300"), "");
  EXPECT_EQ(c->Query("GET:Wait"), "0");
  EXPECT_NEAR(control_->GetGroundTruth()->pose.y_mm, 550.0, 1e-6);
  ASSERT_TRUE(control_->Touch(TouchKind::kHeadPat).ok());
  EXPECT_EQ(c->Query("GET:Head_Pat"), "1");
}

// Starting servers of its own on one simulated world.
class RcodeServerStartTest : public ::testing::Test {
 protected:
  StatusOr<std::unique_ptr<RcodeServer>> Start(uint16_t port,
                                               std::string bind_address = "127.0.0.1") {
    RcodeServerOptions o;
    o.bind_address = std::move(bind_address);
    o.port = port;
    return RcodeServer::Start(&control_, o);
  }

  SimControl control_{WorldOptions{}, SimControlOptions{.speed = 0.0}};
};

TEST_F(RcodeServerStartTest, RefusesNonLoopbackAddresses) {
  for (const char* addr : {"0.0.0.0", "192.168.1.10", "::"}) {
    const auto s = Start(0, addr);
    ASSERT_FALSE(s.ok()) << addr;
    EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  }
}

TEST_F(RcodeServerStartTest, PortInUseIsUnavailable) {
  auto first = Start(0);
  ASSERT_TRUE(first.ok());
  const auto second = Start((*first)->port());
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), StatusCode::kUnavailable);
}

TEST_F(RcodeServerStartTest, StopIsIdempotentAndClosesClients) {
  auto server = Start(0);
  ASSERT_TRUE(server.ok());
  RcodeTestClient c;
  ASSERT_TRUE(c.Connect((*server)->port()));
  EXPECT_EQ(c.ReadBanner().back(), "<ACK>");
  (*server)->Stop();
  (*server)->Stop();
  EXPECT_FALSE(c.Next().has_value());
  EXPECT_TRUE(c.closed());
}

}  // namespace
}  // namespace aibo::sim
