#include "rcode_bridge/sim/sim_config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace aibo::sim {
namespace {

std::string WriteTemp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::path(::testing::TempDir()) / name;
  std::ofstream(path) << text;
  return path.string();
}

TEST(SimConfigTest, ParseSpeed) {
  EXPECT_EQ(ParseSpeed("max").value(), 0.0);
  EXPECT_EQ(ParseSpeed("2.5").value(), 2.5);
  EXPECT_FALSE(ParseSpeed("0").ok());
  EXPECT_FALSE(ParseSpeed("-1").ok());
  EXPECT_FALSE(ParseSpeed("fast").ok());
}

TEST(SimConfigTest, ParsePoint) {
  const auto p = ParsePoint("100.5,-20");
  ASSERT_TRUE(p.ok());
  EXPECT_DOUBLE_EQ(p->x_mm, 100.5);
  EXPECT_DOUBLE_EQ(p->y_mm, -20);
  EXPECT_FALSE(ParsePoint("100").ok());
  EXPECT_FALSE(ParsePoint("a,b").ok());
}

TEST(SimConfigTest, ParseScriptedEvent) {
  const auto say = ParseScriptedEvent(ScriptedEvent::Kind::kSay, "2.5:37");
  ASSERT_TRUE(say.ok());
  EXPECT_EQ(say->at_ms, 2500);
  EXPECT_EQ(say->voice_id, 37);
  const auto pat = ParseScriptedEvent(ScriptedEvent::Kind::kPatHead, "4");
  ASSERT_TRUE(pat.ok());
  EXPECT_EQ(pat->at_ms, 4000);
  const auto ball = ParseScriptedEvent(ScriptedEvent::Kind::kPlaceBall, "1:300,400");
  ASSERT_TRUE(ball.ok());
  EXPECT_DOUBLE_EQ(ball->ball.y_mm, 400);
  EXPECT_FALSE(ParseScriptedEvent(ScriptedEvent::Kind::kSay, "3").ok());
  EXPECT_FALSE(ParseScriptedEvent(ScriptedEvent::Kind::kSay, "3:70").ok());
  EXPECT_FALSE(ParseScriptedEvent(ScriptedEvent::Kind::kPatHead, "3:1").ok());
  EXPECT_FALSE(ParseScriptedEvent(ScriptedEvent::Kind::kPatHead, "-1").ok());
}

TEST(SimConfigTest, LoadsEveryKey) {
  const std::string path = WriteTemp("sim_full.toml", R"(
seed = 7
speed = "max"
[server]
port = 0
[limits]
max_variables = 12
max_queued_actions = 3
reply_buffer_kib = 32
idle_timeout_s = 0.25
[yard]
width_mm = 2000
depth_mm = 1800.5
[ball]
x_mm = 300
y_mm = 400
[robot]
heading_deg = 45
[noise]
scale = 0
[busy_lab]
enabled = true
false_voices_per_minute = 2.5
[clock]
start_hour = 9
[[event]]
at_s = 1.5
say = 37
[[event]]
at_s = 2
touch = "back"
[[event]]
at_s = 3
ball = [10, 20]
[[event]]
at_s = 4
remove_ball = true
)");
  SimConfig c;
  ASSERT_TRUE(LoadTomlConfig(path, &c).ok());
  EXPECT_EQ(c.world.seed, 7u);
  EXPECT_EQ(c.speed, 0.0);
  EXPECT_EQ(c.server.port, 0);
  EXPECT_EQ(c.server.interpreter.max_user_variables, 12u);
  EXPECT_EQ(c.world.max_queued_actions, 3u);
  EXPECT_EQ(c.server.max_unsent_reply_bytes, 32u * 1024);
  EXPECT_EQ(c.server.idle_timeout, std::chrono::milliseconds(250));
  EXPECT_DOUBLE_EQ(c.world.yard.width_mm, 2000);
  EXPECT_DOUBLE_EQ(c.world.yard.depth_mm, 1800.5);
  ASSERT_TRUE(c.world.ball.has_value());
  EXPECT_DOUBLE_EQ(c.world.ball->x_mm, 300);
  EXPECT_DOUBLE_EQ(c.world.robot.start_pose.heading_deg, 45);
  EXPECT_EQ(c.noise_scale, 0.0);
  EXPECT_TRUE(c.world.busy_lab.enabled);
  EXPECT_DOUBLE_EQ(c.world.busy_lab.false_voices_per_minute, 2.5);
  EXPECT_EQ(c.world.clock_start_s, 9 * 3600);
  ASSERT_EQ(c.script.size(), 4u);
  EXPECT_EQ(c.script[0].kind, ScriptedEvent::Kind::kSay);
  EXPECT_EQ(c.script[0].at_ms, 1500);
  EXPECT_EQ(c.script[1].kind, ScriptedEvent::Kind::kPressBack);
  EXPECT_EQ(c.script[2].kind, ScriptedEvent::Kind::kPlaceBall);
  EXPECT_DOUBLE_EQ(c.script[2].ball.y_mm, 20);
  EXPECT_EQ(c.script[3].kind, ScriptedEvent::Kind::kRemoveBall);
}

TEST(SimConfigTest, KeysNotInTheFileKeepTheirValues) {
  const std::string path = WriteTemp("sim_partial.toml", "[ball]\npresent = false\n");
  SimConfig c;
  c.speed = 3;
  ASSERT_TRUE(LoadTomlConfig(path, &c).ok());
  EXPECT_EQ(c.speed, 3);
  EXPECT_FALSE(c.world.ball.has_value());
  EXPECT_EQ(c.server.port, kDefaultRcodePort);
  const SimConfig defaults;
  EXPECT_EQ(c.server.interpreter.max_user_variables,
            defaults.server.interpreter.max_user_variables);
  EXPECT_EQ(c.server.idle_timeout, defaults.server.idle_timeout);
}

TEST(SimConfigTest, Errors) {
  SimConfig c;
  EXPECT_EQ(LoadTomlConfig(WriteTemp("dir_missing", "") + ".nope", &c).code(),
            StatusCode::kNotFound);
  const auto bad_syntax = LoadTomlConfig(WriteTemp("bad.toml", "seed = = 1\n"), &c);
  EXPECT_EQ(bad_syntax.code(), StatusCode::kInvalidArgument);
  const auto bad_type =
      LoadTomlConfig(WriteTemp("type.toml", "[yard]\nwidth_mm = \"wide\"\n"), &c);
  EXPECT_EQ(bad_type.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad_type.message().find("width_mm"), std::string::npos);
  EXPECT_EQ(LoadTomlConfig(WriteTemp("speed.toml", "speed = -2\n"), &c).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(LoadTomlConfig(WriteTemp("port.toml", "[server]\nport = 70000\n"), &c).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(LoadTomlConfig(WriteTemp("ev.toml", "[[event]]\nat_s = 1\n"), &c).code(),
            StatusCode::kInvalidArgument);
  // Each limit names itself and its range; a float is no count.
  for (const auto& [text, named] : std::vector<std::pair<std::string, std::string>>{
           {"[limits]\nmax_variables = 0\n",
            "'limits.max_variables' must be an integer 1.."},
           {"[limits]\nmax_queued_actions = 2.5\n", "'limits.max_queued_actions'"},
           {"[limits]\nreply_buffer_kib = 0\n", "'limits.reply_buffer_kib'"},
           {"[limits]\nidle_timeout_s = -1\n", "'limits.idle_timeout_s' must be 0..1e6"},
           {"[limits]\nidle_timeout_s = \"long\"\n", "idle_timeout_s"},
           {"[server]\nport = 21002.5\n", "'server.port' must be an integer 0..65535"},
           // A misspelt key is refused naming its line, itself and the keys its
           // table knows.
           {"seed = 3\n[limits]\nmax_variable = 2\n",
            "line 3: unknown key 'limits.max_variable' (known in [limits]: "
            "max_variables, "
            "max_queued_actions, reply_buffer_kib, idle_timeout_s)"},
           {"[limit]\nmax_variables = 2\n",
            "unknown key 'limit' (known at the top: seed,"},
           {"limits = 3\n", "'limits' must be a table"},
           {"[[event]]\nat_s = 1\nsay = 3\nsaid = 4\n", "unknown key 'event.said'"},
       }) {
    const Status s = LoadTomlConfig(WriteTemp("limits.toml", text), &c);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << text;
    EXPECT_NE(s.message().find(named), std::string::npos) << s.message();
  }
}

}  // namespace
}  // namespace aibo::sim
