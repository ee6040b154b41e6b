#include "rcode_bridge/bridge_config.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

namespace aibo::rcode {
namespace {

namespace fs = std::filesystem;

// A directory of this test's own (ctest runs the tests side by side).
class BridgeConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::path(::testing::TempDir()) / "bridge_config.XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const fs::path path = dir_ / name;
    std::ofstream(path) << text;
    return path.string();
  }
  fs::path dir_;
};

TEST_F(BridgeConfigTest, AGoodFileSetsEveryField) {
  const std::string path = Write("aibo1.toml", R"(
robot = "192.168.0.21:21002"
actions = "../actions-ers210.toml"
frame_rate = 12.5
action_timeout_ms = 8000
wait_poll_ms = 20
[aibod]
addr = "unix:/run/aibod/aibod.sock"
context = "lab"
tls = true
ca_file = "/etc/ssl/lab-ca.pem"
cert = "me.pem"
key = "me.key"
token_file = "robot.token"
)");
  BridgeSettings s;
  const Status loaded = LoadBridgeConfig(path, &s);
  ASSERT_TRUE(loaded.ok()) << loaded.ToString();
  EXPECT_EQ(s.robot, "192.168.0.21:21002");
  // Relative paths are the file's, wherever the bridge was started.
  EXPECT_EQ(s.actions, (dir_.parent_path() / "actions-ers210.toml").string());
  EXPECT_DOUBLE_EQ(s.frame_rate, 12.5);
  EXPECT_EQ(s.action_timeout_ms, 8000);
  EXPECT_EQ(s.wait_poll_ms, 20);
  EXPECT_EQ(s.aibod.addr, "unix:/run/aibod/aibod.sock");
  EXPECT_EQ(s.aibod.context, "lab");
  EXPECT_TRUE(s.aibod.tls);
  EXPECT_EQ(s.aibod.ca_file, "/etc/ssl/lab-ca.pem");
  EXPECT_EQ(s.aibod.cert, (dir_ / "me.pem").string());
  EXPECT_EQ(s.aibod.key, (dir_ / "me.key").string());
  EXPECT_EQ(s.aibod.token_file, (dir_ / "robot.token").string());
}

TEST_F(BridgeConfigTest, KeysTheFileLeavesOutKeepTheirValues) {
  BridgeSettings s;
  s.frame_rate = 3;
  ASSERT_TRUE(LoadBridgeConfig(Write("part.toml", "robot = \"h:1\"\n"), &s).ok());
  EXPECT_EQ(s.robot, "h:1");
  EXPECT_DOUBLE_EQ(s.frame_rate, 3);
  EXPECT_EQ(s.actions, BridgeSettings{}.actions);
  EXPECT_EQ(s.aibod.addr, "");
  EXPECT_EQ(s.aibod.token_file, "");
}

TEST_F(BridgeConfigTest, BadFilesAreRefusedNamingFileLineAndKey) {
  for (const auto& [text, named] : std::vector<std::pair<std::string, std::string>>{
           {"robot = \"h:1\"\nrobt = \"h:2\"\n",
            "line 2: unknown key 'robt' (known at the top: robot, actions,"},
           {"[aibod]\naddr = \"x:1\"\ntoken = \"s3cret\"\n",
            "line 3: unknown key 'aibod.token' (known in [aibod]: addr, context,"},
           {"[robot]\nhost = 1\n", "line 1: 'robot' must be a string"},
           {"robot = \"no-port\"\n", "line 1: 'robot' expected HOST:PORT, got 'no-port'"},
           {"\nframe_rate = 0\n", "line 2: 'frame_rate' must be a number in (0, 1000]"},
           {"wait_poll_ms = 2.5\n", "line 1: 'wait_poll_ms' must be an integer"},
           {"action_timeout_ms = -1\n", "line 1: 'action_timeout_ms' must be an integer"},
           {"aibod = \"x:1\"\n", "line 1: 'aibod' must be a table"},
           {"[aibod]\ntls = \"yes\"\n", "line 2: 'aibod.tls' must be true or false"},
           {"[aibod]\ncert = 7\n", "line 2: 'aibod.cert' must be a string"},
           {"robot = \n", "line 1: "},
       }) {
    const std::string path = Write("bad.toml", text);
    BridgeSettings s;
    const Status st = LoadBridgeConfig(path, &s);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << text;
    EXPECT_NE(st.message().find(path + ": " + named), std::string::npos) << st.message();
    // Nothing of a refused file is taken.
    EXPECT_EQ(s.robot, BridgeSettings{}.robot) << text;
  }
}

TEST_F(BridgeConfigTest, AMissingFileIsNotFound) {
  BridgeSettings s;
  const Status st = LoadBridgeConfig((dir_ / "none.toml").string(), &s);
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("none.toml"), std::string::npos);
}

TEST(BridgeConfigOverrideTest, FlagsGivenWinFieldByField) {
  clients::ConnectionFlags file;
  file.addr = "unix:/run/aibod/aibod.sock";
  file.token_file = "/etc/aibo-learn/robot.token";
  clients::ConnectionFlags flags;
  flags.addr = "127.0.0.1:50051";
  flags.tls = true;
  const clients::ConnectionFlags out = OverrideConnection(file, flags);
  EXPECT_EQ(out.addr, "127.0.0.1:50051");
  EXPECT_EQ(out.token_file, "/etc/aibo-learn/robot.token");
  EXPECT_TRUE(out.tls);
}

TEST(ParseHostPortTest, HostAndPortOrAQuotedError) {
  std::string host;
  uint16_t port = 0;
  ASSERT_TRUE(ParseHostPort("10.0.0.2:21002", &host, &port).ok());
  EXPECT_EQ(host, "10.0.0.2");
  EXPECT_EQ(port, 21002);
  EXPECT_FALSE(ParseHostPort(":1", &host, &port).ok());
  EXPECT_FALSE(ParseHostPort("h:70000", &host, &port).ok());
  const Status long_one = ParseHostPort(std::string(1000, 'h'), &host, &port);
  EXPECT_LT(long_one.message().size(), 120u);
}

}  // namespace
}  // namespace aibo::rcode
