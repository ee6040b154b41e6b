#include "rcode_bridge/robot_client.h"

#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "rcode_bridge/action_map.h"
#include "rcode_bridge/sim/rcode_server.h"
#include "rcode_bridge/sim/sim_control.h"
#include "tests/rcode_bridge/fake_robot.h"
#include "tests/rcode_bridge/sim/quiet_sim.h"

namespace aibo::rcode {
namespace {

using aibo::testing::FakeRobot;
namespace asio = boost::asio;
using asio::ip::tcp;
using std::chrono::milliseconds;

RobotClientOptions Options(uint16_t port) {
  RobotClientOptions o;
  o.port = port;
  o.connect_timeout = milliseconds(3000);
  o.banner_timeout = milliseconds(5000);
  o.silence_timeout = milliseconds(500);
  o.reply_timeout = milliseconds(5000);
  o.wait_poll_interval = milliseconds(5);
  return o;
}

// --- Against aibo-sim -------------------------------------------------------

class RobotClientSimTest : public aibo::testing::QuietSimTest {
 protected:
  void SetUp() override {
    QuietSimTest::SetUp();
    if (HasFatalFailure()) return;
    client_ = std::make_unique<RobotClient>(Options(rcode_->port()));
    const Status s = client_->Connect();
    ASSERT_TRUE(s.ok()) << s.ToString();
  }

  std::unique_ptr<RobotClient> client_;
};

TEST_F(RobotClientSimTest, ConnectsPastBanner) {
  EXPECT_TRUE(client_->connected());
  ASSERT_FALSE(client_->banner().empty());
  EXPECT_NE(client_->banner()[0].find("R-CODE"), std::string::npos);
  EXPECT_TRUE(client_->TakeEvents().empty());
}

TEST_F(RobotClientSimTest, GetAndReadSensorsFivePerPrint) {
  const auto hour = client_->Get("Hour");
  ASSERT_TRUE(hour.ok()) << hour.status().ToString();
  EXPECT_EQ(*hour, 14);

  const std::vector<std::string> five = {"Hour", "Wait", "Head_Pan", "Head_Tilt",
                                         "Brightness"};
  const auto v = client_->ReadSensors(five);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  ASSERT_EQ(v->size(), 5u);
  EXPECT_EQ((*v)[0], 14);
  EXPECT_EQ((*v)[1], 0);

  // Seven names: two PRINT lines in one write, values in order.
  const std::vector<std::string> seven = {"Hour",       "Wait", "Head_Pan", "Head_Tilt",
                                          "Brightness", "Hour", "Distance"};
  const auto w = client_->ReadSensors(seven);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  ASSERT_EQ(w->size(), 7u);
  EXPECT_EQ((*w)[5], 14);
  EXPECT_GT((*w)[6], 0);
  EXPECT_TRUE(client_->TakeEvents().empty());
}

TEST_F(RobotClientSimTest, PlayThenWaitIdle) {
  ASSERT_TRUE(client_->Send("PLAY:ACTION:MOVE_HEAD:-45:-20").ok());
  const Status idle = client_->WaitIdle(milliseconds(10000));
  ASSERT_TRUE(idle.ok()) << idle.ToString();
  const std::vector<std::string> head = {"Head_Pan", "Head_Tilt", "Wait"};
  const auto v = client_->ReadSensors(head);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(*v, (std::vector<int>{-45, -20, 0}));
}

TEST_F(RobotClientSimTest, ErrorRepliesAreReportedNotFatal) {
  const Status bad = client_->Send("PLAY:ACTION:FOO");
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("ERROR:"), std::string::npos) << bad.message();
  EXPECT_TRUE(client_->connected());

  EXPECT_EQ(client_->Get("No_Such_Var").status().code(), StatusCode::kInvalidArgument);
  const std::vector<std::string> names = {"Hour", "No_Such_Var"};
  EXPECT_EQ(client_->ReadSensors(names).status().code(), StatusCode::kInvalidArgument);

  // Still in step with the robot.
  const auto hour = client_->Get("Hour");
  ASSERT_TRUE(hour.ok()) << hour.status().ToString();
  EXPECT_EQ(*hour, 14);
  EXPECT_TRUE(client_->connected());
  EXPECT_EQ(client_->Send("SET:Foo\nBAR").code(), StatusCode::kInvalidArgument);
}

TEST_F(RobotClientSimTest, EveryMappedActionRunsAndTouchIsFeedback) {
  const auto map = LoadActionMap(AIBO_ACTIONS_ERS210_TOML);
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  for (const auto& info : learning::ActionCatalogue()) {
    const auto& command = map->CommandFor(info.id);
    if (!command) continue;
    const Status s = client_->Send(*command);
    ASSERT_TRUE(s.ok()) << info.name << ": " << s.ToString();
    const Status idle = client_->WaitIdle(milliseconds(30000));
    ASSERT_TRUE(idle.ok()) << info.name << ": " << idle.ToString();
  }
  ASSERT_TRUE(control_->Touch(sim::TouchKind::kBackPress).ok());
  const std::vector<std::string> touch = map->TouchSensors();
  const auto v = client_->ReadSensors(touch);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  ASSERT_EQ(v->size(), 2u);
  EXPECT_EQ((*v)[0], 0);
  EXPECT_EQ((*v)[1], 1);
  EXPECT_EQ(map->FeedbackFor(TouchEvent{touch[1]}), Feedback::kScold);
}

TEST_F(RobotClientSimTest, DisconnectThenCallsAreUnavailableAndReconnectWorks) {
  client_->Disconnect();
  EXPECT_FALSE(client_->connected());
  EXPECT_EQ(client_->Get("Hour").status().code(), StatusCode::kUnavailable);
  // The server takes a new client once the old one is gone.
  Status s;
  for (int i = 0; i < 50; ++i) {
    s = client_->Connect();
    if (s.ok()) break;
    std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_TRUE(client_->Get("Hour").ok());
}

// --- Against a misbehaving robot ---------------------------------------------

constexpr std::string_view kBanner = "R-CODE fake\r\n<READY>\r\n\x06";

TEST(RobotClientFakeTest, RefusedConnection) {
  uint16_t port = 0;
  {
    asio::io_context io;
    tcp::acceptor a(io, tcp::endpoint(asio::ip::make_address_v4("127.0.0.1"), 0));
    port = a.local_endpoint().port();
  }
  RobotClient c(Options(port));
  const Status s = c.Connect();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.ToString();
  EXPECT_FALSE(c.connected());
}

TEST(RobotClientFakeTest, SlowBannerWithControlBytesInsideIsAccepted) {
  FakeRobot robot([](tcp::socket& s) {
    for (std::string_view part :
         {"AIBO ER", "S-210\r\n", "\x16mem 1\r\n", "<REA", "DY>\r\n"}) {
      FakeRobot::Write(s, part);
      std::this_thread::sleep_for(milliseconds(100));
    }
    FakeRobot::Write(s, "\x06");
    asio::streambuf buf;
    FakeRobot::WaitForClose(s, buf);
  });
  RobotClient c(Options(robot.port()));
  const Status st = c.Connect();
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(c.banner(), (std::vector<std::string>{"AIBO ERS-210", "mem 1"}));
}

TEST(RobotClientFakeTest, EndlessBannerIsCountedNotKept) {
  FakeRobot robot([](tcp::socket& s) {
    for (int i = 0; i < 1000; ++i)
      FakeRobot::Write(s, "line " + std::to_string(i) + "\r\n");
    FakeRobot::Write(s, std::string(100'000, 'x'));  // one line past the reader's limit
    FakeRobot::Write(s, "\r\n");
    asio::streambuf buf;
    FakeRobot::WaitForClose(s, buf);
  });
  RobotClientOptions o = Options(robot.port());
  o.banner_timeout = milliseconds(500);
  o.max_banner_lines = 3;
  RobotClient c(o);
  const Status st = c.Connect();
  EXPECT_EQ(st.code(), StatusCode::kUnavailable);
  EXPECT_NE(st.message().find("(after 1001 banner lines, the last '" +
                              std::string(64, 'x') + "...')"),
            std::string::npos)
      << st.message();
  EXPECT_EQ(c.banner(), (std::vector<std::string>{"line 0", "line 1", "line 2"}));
}

TEST(RobotClientFakeTest, SilentBannerIsUnavailable) {
  FakeRobot robot([](tcp::socket& s) {
    FakeRobot::Write(s, "AIBO\r\n");
    asio::streambuf buf;
    FakeRobot::WaitForClose(s, buf);
  });
  RobotClient c(Options(robot.port()));
  const Status st = c.Connect();
  EXPECT_EQ(st.code(), StatusCode::kUnavailable) << st.ToString();
  EXPECT_NE(st.message().find("silent"), std::string::npos) << st.message();
}

TEST(RobotClientFakeTest, DropMidLineIsUnavailable) {
  FakeRobot robot([](tcp::socket& s) {
    FakeRobot::Write(s, kBanner);
    asio::streambuf buf;
    const std::string line = FakeRobot::ReadLine(s, buf);
    FakeRobot::Write(s, line + "\r\n12");  // echo, then half a value
  });
  RobotClient c(Options(robot.port()));
  ASSERT_TRUE(c.Connect().ok());
  const auto v = c.Get("Hour");
  EXPECT_EQ(v.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(v.status().message().find("mid-line"), std::string::npos)
      << v.status().message();
  EXPECT_FALSE(c.connected());
  EXPECT_EQ(c.Get("Hour").status().code(), StatusCode::kUnavailable);
}

TEST(RobotClientFakeTest, GarbageAndUnrelatedLinesAreSkipped) {
  FakeRobot robot([](tcp::socket& s) {
    FakeRobot::Write(s, kBanner);
    asio::streambuf buf;
    std::string line = FakeRobot::ReadLine(s, buf);  // GET:Hour
    FakeRobot::Write(s, "trace before\r\nERROR: stray\r\n" + line +
                            "\r\n\x01\x02\xff garbage\r\nStopped.\r\n\x06" + "\x15" +
                            "7\r\n");
    line = FakeRobot::ReadLine(s, buf);  // the PRINT line
    FakeRobot::Write(s, line + "\r\n1 2 3\r\n" + "\x16" + "4 5 6 7 8\r\n");
    FakeRobot::WaitForClose(s, buf);
  });
  RobotClient c(Options(robot.port()));
  ASSERT_TRUE(c.Connect().ok());
  const auto v = c.Get("Hour");
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(*v, 7);
  const std::vector<std::string> names = {"A", "B", "C", "D", "E"};
  const auto r = c.ReadSensors(names);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(*r, (std::vector<int>{4, 5, 6, 7, 8}));
  const auto events = c.TakeEvents();
  std::vector<RobotEvent::Kind> kinds;
  for (const auto& e : events) kinds.push_back(e.kind);
  using K = RobotEvent::Kind;
  EXPECT_EQ(kinds, (std::vector<K>{K::kLine, K::kError, K::kMalformed, K::kLine, K::kNak,
                                   K::kLine, K::kSyn}))
      << events.size();
  ASSERT_EQ(events.size(), 7u);
  EXPECT_EQ(events[0].text, "trace before");
  EXPECT_EQ(events[3].text, "Stopped.");
  EXPECT_EQ(events[5].text, "1 2 3");
  EXPECT_TRUE(c.connected());
}

TEST(RobotClientFakeTest, SilentAfterRequestIsUnavailable) {
  FakeRobot robot([](tcp::socket& s) {
    FakeRobot::Write(s, kBanner);
    asio::streambuf buf;
    FakeRobot::WaitForClose(s, buf);  // reads the request, never answers
  });
  RobotClient c(Options(robot.port()));
  ASSERT_TRUE(c.Connect().ok());
  const auto start = std::chrono::steady_clock::now();
  const Status st = c.Send("PLAY:ACTION:SIT");
  EXPECT_EQ(st.code(), StatusCode::kUnavailable);
  EXPECT_NE(st.message().find("silent"), std::string::npos) << st.message();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(20));
  EXPECT_FALSE(c.connected());
}

TEST(RobotClientFakeTest, ChattyRobotThatNeverAnswersHitsReplyTimeout) {
  FakeRobot robot([](tcp::socket& s) {
    FakeRobot::Write(s, kBanner);
    asio::streambuf buf;
    const std::string line = FakeRobot::ReadLine(s, buf);
    FakeRobot::Write(s, line + "\r\n");
    boost::system::error_code ec;
    for (int i = 0; i < 200; ++i) {  // trace output, never the value
      asio::write(s, asio::buffer(std::string_view("trace\r\n")), ec);
      if (ec) break;
      std::this_thread::sleep_for(milliseconds(20));
    }
  });
  RobotClientOptions o = Options(robot.port());
  o.reply_timeout = milliseconds(1000);
  o.max_queued_events = 4;
  RobotClient c(o);
  ASSERT_TRUE(c.Connect().ok());
  const auto v = c.Get("Hour");
  EXPECT_EQ(v.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(v.status().message().find("within 1000 ms"), std::string::npos)
      << v.status().message();
  EXPECT_EQ(c.TakeEvents().size(), 4u);
  EXPECT_GT(c.dropped_events(), 0u);
}

TEST(RobotClientFakeTest, BinaryOnlyThenCloseIsUnavailable) {
  FakeRobot robot(
      [](tcp::socket& s) { FakeRobot::Write(s, std::string("\x00\x01\xfe\xff", 4)); });
  RobotClient c(Options(robot.port()));
  const Status st = c.Connect();
  EXPECT_EQ(st.code(), StatusCode::kUnavailable) << st.ToString();
}

}  // namespace
}  // namespace aibo::rcode
