#include "rcode_bridge/bridge.h"

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "aibo/v1/robot_link.grpc.pb.h"
#include "common/inbox.h"
#include "rcode_bridge/sim/rcode_server.h"
#include "rcode_bridge/sim/sim_control.h"

namespace aibo::rcode {
namespace {

namespace v1 = aibo::v1;
using std::chrono::milliseconds;

ActionMap Map() {
  auto map = LoadActionMap(AIBO_ACTIONS_ERS210_TOML);
  EXPECT_TRUE(map.ok()) << map.status().ToString();
  return *map;
}

TEST(BuildFrameTest, EveryVariableByNameWithRawValuesClockAndSeq) {
  const v1::BridgeMessage m = BuildFrame({"Distance", "Pink_Ball"}, {412, 1}, 1234, 7);
  ASSERT_TRUE(m.has_frame());
  ASSERT_EQ(m.frame().values_size(), 2);
  EXPECT_EQ(m.frame().values(0).name(), "Distance");
  EXPECT_EQ(m.frame().values(0).raw(), 412);
  EXPECT_EQ(m.frame().values(1).name(), "Pink_Ball");
  EXPECT_EQ(m.frame().values(1).raw(), 1);
  EXPECT_EQ(m.frame().robot_time_ms(), 1234);
  EXPECT_EQ(m.frame().seq(), 7u);
}

TEST(BuildFeedbackTest, TouchAndVoiceFollowTheMap) {
  const ActionMap map = Map();
  const std::vector<std::string> names = {"Head_Pat", "Back_ON", "AU_Voice",
                                          "AU_Voice_ID"};
  EXPECT_TRUE(BuildFeedback(map, names, {0, 0, 0, 20}, 1).empty());

  auto pat = BuildFeedback(map, names, {1, 0, 0, 0}, 5);
  ASSERT_EQ(pat.size(), 1u);
  EXPECT_EQ(pat[0].touch().sensor(), v1::TouchEvent::SENSOR_HEAD);
  EXPECT_EQ(pat[0].touch().robot_time_ms(), 5);

  auto back = BuildFeedback(map, names, {0, 1, 0, 0}, 5);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].touch().sensor(), v1::TouchEvent::SENSOR_BACK);

  auto voice = BuildFeedback(map, names, {0, 0, 1, 22}, 5);
  ASSERT_EQ(voice.size(), 1u);
  EXPECT_EQ(voice[0].voice().voice_id(), 22);

  // A phrase the map does not know, and an id without the latched flag.
  EXPECT_TRUE(BuildFeedback(map, names, {0, 0, 1, 5}, 5).empty());
  EXPECT_TRUE(BuildFeedback(map, names, {0, 0, 0, 22}, 5).empty());
}

TEST(BridgeCreateTest, RefusesBadOptions) {
  BridgeOptions o;
  o.frame_rate = 0;
  EXPECT_EQ(Bridge::Create(o, Map()).status().code(), StatusCode::kInvalidArgument);
  o.frame_rate = 10;
  o.dry_run = true;
  EXPECT_EQ(Bridge::Create(o, Map()).status().code(), StatusCode::kInvalidArgument);
}

// aibod's side of RobotLink, controlled by the test.
class FakeRobotLink final : public v1::RobotLink::Service {
 public:
  grpc::Status Connect(
      grpc::ServerContext* ctx,
      grpc::ServerReaderWriter<v1::RobotCommand, v1::BridgeMessage>* stream) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stream_ = stream;
      ++links_;
    }
    v1::BridgeMessage m;
    while (!ctx->IsCancelled() && stream->Read(&m)) inbox.Push(m);
    std::lock_guard<std::mutex> lock(mu_);
    stream_ = nullptr;
    return grpc::Status::OK;
  }
  bool Send(const v1::RobotCommand& c) {
    std::lock_guard<std::mutex> lock(mu_);
    return stream_ != nullptr && stream_->Write(c);
  }
  int links() {
    std::lock_guard<std::mutex> lock(mu_);
    return links_;
  }
  Inbox<v1::BridgeMessage> inbox;

 private:
  std::mutex mu_;
  grpc::ServerReaderWriter<v1::RobotCommand, v1::BridgeMessage>* stream_ = nullptr;
  int links_ = 0;
};

class BridgeSimTest : public ::testing::Test {
 protected:
  void SetUp() override {
    sim::WorldOptions wo;
    wo.noise = sim::NoiseOptions{}.Scaled(0.0);
    control_ =
        std::make_unique<sim::SimControl>(wo, sim::SimControlOptions{.speed = 0.0});
    StartSim(0);

    StartLink(0);
    const int port = link_port_;

    BridgeOptions o;
    o.robot.port = sim_->port();
    o.robot.silence_timeout = milliseconds(500);
    o.robot.wait_poll_interval = milliseconds(5);
    o.aibod = clients::Connection("127.0.0.1:" + std::to_string(port));
    o.frame_rate = 50;
    o.robot_backoff.initial_delay = milliseconds(20);
    o.robot_backoff.max_delay = milliseconds(200);
    o.aibod_backoff.initial_delay = milliseconds(20);
    o.aibod_backoff.max_delay = milliseconds(200);
    auto bridge = Bridge::Create(o, Map());
    ASSERT_TRUE(bridge.ok()) << bridge.status().ToString();
    bridge_ = std::move(*bridge);
    runner_ = std::thread([this] { EXPECT_TRUE(bridge_->Run().ok()); });
  }
  void TearDown() override {
    if (bridge_) bridge_->Shutdown();
    if (runner_.joinable()) runner_.join();
    if (server_) server_->Shutdown();
    if (sim_) sim_->Stop();
  }
  // aibod's side on `port` (0: a free one, remembered in link_port_).
  void StartLink(int port) {
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:" + std::to_string(port),
                             grpc::InsecureServerCredentials(), &link_port_);
    builder.RegisterService(&link_);
    server_ = builder.BuildAndStart();
    ASSERT_TRUE(server_ != nullptr);
  }
  void StartSim(uint16_t port) {
    sim::RcodeServerOptions so;
    so.port = port;
    auto server = sim::RcodeServer::Start(control_.get(), so);
    ASSERT_TRUE(server.ok()) << server.status().ToString();
    sim_ = std::move(*server);
  }
  static v1::RobotCommand Action(uint64_t id, int action) {
    v1::RobotCommand c;
    c.mutable_action()->set_command_id(id);
    c.mutable_action()->mutable_action()->set_id(action);
    c.mutable_action()->set_timeout_ms(5000);
    return c;
  }

  std::unique_ptr<sim::SimControl> control_;
  std::unique_ptr<sim::RcodeServer> sim_;
  FakeRobotLink link_;
  int link_port_ = 0;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<Bridge> bridge_;
  std::thread runner_;
};

TEST_F(BridgeSimTest, StreamsFramesOfEveryVariable) {
  auto f = link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); });
  ASSERT_TRUE(f);
  std::vector<std::string> names;
  for (const auto& v : f->frame().values()) {
    EXPECT_EQ(v.value_case(), v1::SensorValue::kRaw) << v.name();
    names.push_back(v.name());
  }
  EXPECT_EQ(names, bridge_->read_names());
  EXPECT_NE(std::find(names.begin(), names.end(), "Distance"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "Head_Pat"), names.end());
  auto g = link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); });
  ASSERT_TRUE(g);
  EXPECT_GT(g->frame().seq(), f->frame().seq());
}

TEST_F(BridgeSimTest, RunsAnActionAndReportsItFinishedThenAFrame) {
  ASSERT_TRUE(
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); }));
  ASSERT_TRUE(link_.Send(Action(42, 1)));  // sit_down
  auto done =
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_finished(); });
  ASSERT_TRUE(done);
  EXPECT_EQ(done->finished().command_id(), 42u);
  EXPECT_TRUE(done->finished().ok()) << done->finished().error();
  auto truth = control_->GetGroundTruth();
  ASSERT_TRUE(truth.ok());
  EXPECT_EQ(truth->posture, sim::Posture::kSitting);
  EXPECT_TRUE(
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); }));

  // do_nothing sends nothing and finishes at once; an unknown id fails.
  ASSERT_TRUE(link_.Send(Action(43, 0)));
  done = link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_finished(); });
  ASSERT_TRUE(done);
  EXPECT_EQ(done->finished().command_id(), 43u);
  EXPECT_TRUE(done->finished().ok());
  ASSERT_TRUE(link_.Send(Action(44, 99)));
  done = link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_finished(); });
  ASSERT_TRUE(done);
  EXPECT_EQ(done->finished().command_id(), 44u);
  EXPECT_FALSE(done->finished().ok());
}

TEST_F(BridgeSimTest, HeadPatIsPraiseBackPressIsScolding) {
  ASSERT_TRUE(
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); }));
  ASSERT_TRUE(control_->Touch(sim::TouchKind::kHeadPat).ok());
  auto t = link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_touch(); });
  ASSERT_TRUE(t);
  EXPECT_EQ(t->touch().sensor(), v1::TouchEvent::SENSOR_HEAD);
  ASSERT_TRUE(control_->Touch(sim::TouchKind::kBackPress).ok());
  t = link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_touch(); });
  ASSERT_TRUE(t);
  EXPECT_EQ(t->touch().sensor(), v1::TouchEvent::SENSOR_BACK);
}

TEST_F(BridgeSimTest, RobotGoneIsLostAndBackAfterReconnect) {
  ASSERT_TRUE(
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); }));
  const uint16_t port = sim_->port();
  sim_->Stop();
  sim_.reset();
  auto lost =
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_lost(); });
  ASSERT_TRUE(lost);
  EXPECT_FALSE(lost->lost().reason().empty());
  StartSim(port);
  ASSERT_TRUE(
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_back(); }));
  ASSERT_TRUE(
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); }));
  EXPECT_GE(bridge_->stats().robot_lost, 1u);
  EXPECT_GE(bridge_->stats().robot_back, 1u);
}

TEST_F(BridgeSimTest, AibodRestartIsReconnected) {
  ASSERT_TRUE(
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); }));
  ASSERT_EQ(link_.links(), 1);
  const int port = link_port_;
  // aibod goes away: a deadline makes Shutdown cancel the open link.
  server_->Shutdown(std::chrono::system_clock::now() + milliseconds(100));
  server_.reset();
  StartLink(port);  // aibod back on the same address
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (link_.links() < 2 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(milliseconds(10));
  }
  ASSERT_EQ(link_.links(), 2);
  // Frames flow again over the new link.
  ASSERT_TRUE(
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); }));
}

// After a long outage gRPC's own reconnect backoff has grown far past the
// bridge's (its next try comes 6 to 20 s after a 30 s outage; the backoff
// stops at 2 min): held to the bridge's, an aibod that is back is linked
// within its max_delay (200 ms here), not when gRPC next happens to try.
TEST_F(BridgeSimTest, AibodBackAfterALongOutageIsRelinkedWithinTheBridgesBackoff) {
  ASSERT_TRUE(
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); }));
  const int port = link_port_;
  server_->Shutdown(std::chrono::system_clock::now() + milliseconds(100));
  server_.reset();
  std::this_thread::sleep_for(std::chrono::seconds(30));
  StartLink(port);
  const auto back = std::chrono::steady_clock::now();
  while (link_.links() < 2 &&
         std::chrono::steady_clock::now() - back < std::chrono::seconds(30)) {
    std::this_thread::sleep_for(milliseconds(10));
  }
  const auto took =
      std::chrono::duration_cast<milliseconds>(std::chrono::steady_clock::now() - back);
  ASSERT_EQ(link_.links(), 2);
  EXPECT_LT(took, std::chrono::seconds(2)) << took.count() << " ms";
  ASSERT_TRUE(
      link_.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); }));
}

TEST(BridgeDryRunTest, PrintsTheRcodeItWouldSend) {
  FakeRobotLink link;
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&link);
  auto server = builder.BuildAndStart();
  ASSERT_TRUE(server != nullptr);
  std::ostringstream out;
  BridgeOptions o;
  o.aibod = clients::Connection("127.0.0.1:" + std::to_string(port));
  o.dry_run = true;
  o.dry_run_out = &out;
  o.frame_rate = 50;
  auto bridge = Bridge::Create(o, Map());
  ASSERT_TRUE(bridge.ok());
  std::thread runner([&] { EXPECT_TRUE((*bridge)->Run().ok()); });
  ASSERT_TRUE(
      link.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_frame(); }));
  v1::RobotCommand c;
  c.mutable_action()->set_command_id(5);
  c.mutable_action()->mutable_action()->set_id(1);
  ASSERT_TRUE(link.Send(c));
  auto done =
      link.inbox.WaitFor([](const v1::BridgeMessage& m) { return m.has_finished(); });
  ASSERT_TRUE(done);
  EXPECT_TRUE(done->finished().ok());
  (*bridge)->Shutdown();
  runner.join();
  server->Shutdown();
  const std::string text = out.str();
  EXPECT_NE(text.find("SET:AutoReset:1\n"), std::string::npos) << text;
  EXPECT_NE(text.find("PRINT:\"%d %d %d %d %d\":Distance:"), std::string::npos) << text;
  EXPECT_NE(text.find("PLAY:ACTION:SIT\n"), std::string::npos) << text;
}

}  // namespace
}  // namespace aibo::rcode
