// Starts the real rcode-bridge against a fake robot that misbehaves before
// its banner ends, and checks the bridge's memory from /proc.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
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

}  // namespace
}  // namespace aibo
