// Starts the real rcode-bridge against a fake robot that misbehaves before
// its banner ends, and checks the bridge's memory from /proc.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <thread>

#include "common/child_process.h"
#include "tests/rcode_bridge/fake_robot.h"
#include "tests/rcode_bridge/proc_status.h"

namespace aibo {
namespace {

using aibo::testing::FakeRobot;
using aibo::testing::kRssMeasuresOurCode;
using aibo::testing::VmRssKib;
using std::chrono::milliseconds;

TEST(RcodeBridgeProcessTest, ARobotThatTalksWithoutEndBeforeReadyCostsNoMemory) {
  std::atomic<bool> go{false}, talked{false};
  // 40 MB of banner lines, then 40 MB of one line that never ends, all within
  // the bridge's 5 s banner timeout. Unbounded, the bridge kept every line:
  // about 50 MB more.
  FakeRobot robot([&go, &talked](FakeRobot::tcp::socket& s) {
    for (int i = 0; i < 1000 && !go; ++i) std::this_thread::sleep_for(milliseconds(10));
    std::string lines;
    while (lines.size() < 1'000'000) lines += std::string(198, 'x') + "\r\n";
    const std::string endless(1'000'000, 'y');
    for (int i = 0; i < 40; ++i) FakeRobot::Write(s, lines);
    for (int i = 0; i < 40; ++i) FakeRobot::Write(s, endless);
    talked = true;
    std::this_thread::sleep_for(milliseconds(300));
  });
  ChildOptions o;
  o.args = {"--robot",   "127.0.0.1:" + std::to_string(robot.port()),
            "--aibod",   "127.0.0.1:1",
            "--actions", AIBO_ACTIONS_ERS210_TOML};
  StatusOr<std::unique_ptr<ChildProcess>> bridge =
      ChildProcess::Start(RCODE_BRIDGE_BIN, o);
  ASSERT_TRUE(bridge.ok()) << bridge.status().ToString();
  const pid_t pid = (*bridge)->pid();
  std::this_thread::sleep_for(milliseconds(500));  // up and connected
  const long idle_kib = VmRssKib(pid);
  ASSERT_GT(idle_kib, 0);
  go = true;
  long peak_kib = idle_kib;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!talked && std::chrono::steady_clock::now() < deadline) {
    peak_kib = std::max(peak_kib, VmRssKib(pid));
    std::this_thread::sleep_for(milliseconds(10));
  }
  ASSERT_TRUE(talked) << "the bridge did not read what the robot sent";
  peak_kib = std::max(peak_kib, VmRssKib(pid));
  if (kRssMeasuresOurCode) {
    EXPECT_LT(peak_kib - idle_kib, 16 * 1024) << "idle " << idle_kib << " KiB";
  }
  std::this_thread::sleep_for(milliseconds(600));  // the robot has gone
  if (kRssMeasuresOurCode) {
    EXPECT_LT(VmRssKib(pid), idle_kib * 11 / 10) << "idle " << idle_kib << " KiB";
  }
  EXPECT_TRUE((*bridge)->Running());
  EXPECT_EQ((*bridge)->Stop(), 0);
}

// A fake robot that notes the bridge's connection and holds it open.
class NotingRobot {
 public:
  NotingRobot()
      : robot_([this](FakeRobot::tcp::socket& s) {
          connected_ = true;
          boost::asio::streambuf buf;
          FakeRobot::WaitForClose(s, buf);
        }) {}
  // A robot nobody connected to is connected to here: closing its acceptor
  // does not end the blocking accept in its thread.
  ~NotingRobot() {
    if (connected_) return;
    boost::asio::io_context io;
    FakeRobot::tcp::socket poke(io);
    boost::system::error_code ec;
    poke.connect({boost::asio::ip::make_address_v4("127.0.0.1"), robot_.port()}, ec);
  }
  uint16_t port() const { return robot_.port(); }
  bool WaitConnected() const {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!connected_ && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(milliseconds(20));
    }
    return connected_;
  }
  bool connected() const { return connected_; }

 private:
  std::atomic<bool> connected_{false};
  FakeRobot robot_;
};

class RcodeBridgeConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl =
        (std::filesystem::path(::testing::TempDir()) / "bridge_config.XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string WriteConfig(const std::string& text) {
    const std::string path = dir_ + "/robot.toml";
    std::ofstream(path) << text;
    return path;
  }
  // The bridge with `args`, its stderr in dir_.
  std::unique_ptr<ChildProcess> Start(std::vector<std::string> args) {
    ChildOptions o;
    o.args = std::move(args);
    o.stderr_path = dir_ + "/stderr";
    StatusOr<std::unique_ptr<ChildProcess>> bridge =
        ChildProcess::Start(RCODE_BRIDGE_BIN, o);
    EXPECT_TRUE(bridge.ok()) << bridge.status().ToString();
    return bridge.ok() ? *std::move(bridge) : nullptr;
  }
  std::string Stderr() const {
    std::ifstream in(dir_ + "/stderr");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  std::string dir_;
};

TEST_F(RcodeBridgeConfigTest, TheFileSaysWhichRobot) {
  NotingRobot robot;
  const std::string config = WriteConfig(
      "robot = \"127.0.0.1:" + std::to_string(robot.port()) + "\"\nactions = \"" +
      AIBO_ACTIONS_ERS210_TOML + "\"\n[aibod]\naddr = \"127.0.0.1:1\"\n");
  std::unique_ptr<ChildProcess> bridge = Start({"--config", config});
  ASSERT_NE(bridge, nullptr);
  EXPECT_TRUE(robot.WaitConnected()) << Stderr();
  EXPECT_TRUE(bridge->Running()) << Stderr();
  EXPECT_EQ(bridge->Stop(), 0);
  EXPECT_NE(Stderr().find("aibod 127.0.0.1:1"), std::string::npos) << Stderr();
}

TEST_F(RcodeBridgeConfigTest, AFlagOverridesTheFile) {
  NotingRobot in_file, in_flag;
  const std::string config = WriteConfig(
      "robot = \"127.0.0.1:" + std::to_string(in_file.port()) + "\"\nactions = \"" +
      AIBO_ACTIONS_ERS210_TOML + "\"\n[aibod]\naddr = \"127.0.0.1:1\"\n");
  std::unique_ptr<ChildProcess> bridge =
      Start({"--config", config, "--robot", "127.0.0.1:" + std::to_string(in_flag.port()),
             "--addr", "127.0.0.1:2"});
  ASSERT_NE(bridge, nullptr);
  EXPECT_TRUE(in_flag.WaitConnected()) << Stderr();
  EXPECT_EQ(bridge->Stop(), 0);
  EXPECT_FALSE(in_file.connected());
  EXPECT_NE(Stderr().find("aibod 127.0.0.1:2"), std::string::npos) << Stderr();
}

TEST_F(RcodeBridgeConfigTest, AnUnknownKeyIsRefusedNamingItsLine) {
  const std::string config =
      WriteConfig("robot = \"127.0.0.1:21002\"\n[aibod]\naddress = \"127.0.0.1:1\"\n");
  std::unique_ptr<ChildProcess> bridge = Start({"--config", config});
  ASSERT_NE(bridge, nullptr);
  EXPECT_EQ(bridge->Wait(), 2);
  EXPECT_NE(Stderr().find(config + ": line 3: unknown key 'aibod.address'"),
            std::string::npos)
      << Stderr();
}

}  // namespace
}  // namespace aibo
