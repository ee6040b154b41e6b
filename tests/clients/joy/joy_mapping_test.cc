#include "clients/joy/joy_mapping.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <tuple>

#include "learning/actions.h"

namespace aibo::joy {
namespace {

using learning::ActionId;

int Id(ActionId a) { return static_cast<int>(a); }

// Tables as sets: the file's order is TOML's, the built-in one is code order.
std::set<std::tuple<bool, int, int, int>> Buttons(const JoyMapping& m) {
  std::set<std::tuple<bool, int, int, int>> s;
  for (const auto& [c, i] : m.buttons)
    s.insert({c.trigger, c.index, static_cast<int>(i.kind), i.action});
  return s;
}
std::set<std::tuple<std::string, int, int>> Keys(const JoyMapping& m) {
  std::set<std::tuple<std::string, int, int>> s;
  for (const auto& [k, i] : m.keys) s.insert({k, static_cast<int>(i.kind), i.action});
  return s;
}

Status ParseError(std::string_view text) {
  StatusOr<JoyMapping> m = ParseJoyMapping(text, "test.toml");
  EXPECT_FALSE(m.ok()) << "parsed: " << text;
  return m.ok() ? Status::Ok() : m.status();
}

TEST(JoyMappingTest, TheShippedFileIsTheBuiltInMapping) {
  StatusOr<JoyMapping> file = LoadJoyMappingFile(AIBO_JOY_DEFAULT_TOML);
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  const JoyMapping def = DefaultJoyMapping();
  EXPECT_EQ(file->require_deadman, def.require_deadman);
  EXPECT_EQ(file->deadman, def.deadman);
  EXPECT_DOUBLE_EQ(file->deadzone, def.deadzone);
  EXPECT_DOUBLE_EQ(file->autorepeat_rate, def.autorepeat_rate);
  EXPECT_DOUBLE_EQ(file->trigger_threshold, def.trigger_threshold);
  EXPECT_EQ(file->left_stick.actions, def.left_stick.actions);
  EXPECT_EQ(file->right_stick.actions, def.right_stick.actions);
  EXPECT_EQ(Buttons(*file), Buttons(def));
  EXPECT_EQ(Keys(*file), Keys(def));
  // And the file says something for every part of the mapping.
  EXPECT_EQ(file->buttons.size(), def.buttons.size());
  EXPECT_EQ(file->keys.size(), def.keys.size());
}

TEST(JoyMappingTest, DefaultsFollowTeleopTwistJoy) {
  const JoyMapping m = DefaultJoyMapping();
  EXPECT_TRUE(m.require_deadman);
  EXPECT_EQ(ControlName(m.deadman), "leftshoulder");
  EXPECT_EQ(m.left_stick.actions[static_cast<int>(Direction::kUp)],
            Id(ActionId::kWalkForward));
  EXPECT_EQ(m.left_stick.actions[static_cast<int>(Direction::kLeft)],
            Id(ActionId::kTurnLeft));
  EXPECT_EQ(m.right_stick.actions[static_cast<int>(Direction::kDown)],
            Id(ActionId::kLookDown));
  // Every intent the issue names has a button: sit, stand, lie down, search,
  // sing, praise, scold, episode done.
  std::set<std::string> names;
  for (const auto& [c, i] : m.buttons) names.insert(IntentName(i));
  for (const char* want :
       {"sit_down", "stand_up", "lie_down", "search_pink_ball", "sing_happy_song",
        "praise", "scold", "episode_done", "stop"}) {
    EXPECT_TRUE(names.count(want)) << want;
  }
  for (const auto& [key, i] : m.keys) EXPECT_TRUE(IsKeyName(key)) << key;
}

TEST(JoyMappingTest, EmptyFileKeepsTheDefaults) {
  StatusOr<JoyMapping> m = ParseJoyMapping("# nothing\n", "empty.toml");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(Buttons(*m), Buttons(DefaultJoyMapping()));
  EXPECT_EQ(Keys(*m), Keys(DefaultJoyMapping()));
}

TEST(JoyMappingTest, FieldsOverrideAndTablesReplaceWhole) {
  StatusOr<JoyMapping> m = ParseJoyMapping(R"(
require_deadman = false
deadman = "lefttrigger"
deadzone = 0.2
autorepeat_rate = 0
trigger_threshold = 0.8
[sticks.right]
up = "look_ahead"
[buttons]
a = "praise"
righttrigger = "walk_forward"
[keyboard]
x = "scold"
ctrl-a = "stop"
)",
                                           "custom.toml");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_FALSE(m->require_deadman);
  EXPECT_EQ(m->deadman, (Control{true, kAxisLeftTrigger}));
  EXPECT_DOUBLE_EQ(m->deadzone, 0.2);
  EXPECT_DOUBLE_EQ(m->autorepeat_rate, 0.0);
  EXPECT_DOUBLE_EQ(m->trigger_threshold, 0.8);
  EXPECT_EQ(m->left_stick.actions, DefaultJoyMapping().left_stick.actions);
  EXPECT_EQ(m->right_stick.actions[0], Id(ActionId::kLookAhead));
  for (int d = 1; d < kNumDirections; ++d) EXPECT_FALSE(m->right_stick.actions[d]);
  ASSERT_EQ(m->buttons.size(), 2u);
  ASSERT_EQ(m->keys.size(), 2u);
  EXPECT_EQ(Keys(*m), (std::set<std::tuple<std::string, int, int>>{
                          {"ctrl-a", static_cast<int>(IntentKind::kStop), -1},
                          {"x", static_cast<int>(IntentKind::kScold), -1}}));
}

TEST(JoyMappingTest, ErrorsNameTheFieldAndLine) {
  Status s = ParseError("deadzone = 0.3\ndeadzone = [\n");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("test.toml:2"), std::string::npos) << s.message();

  s = ParseError("dead_zone = 0.3\n");
  EXPECT_NE(s.message().find("dead_zone: unknown field"), std::string::npos)
      << s.message();
  s = ParseError("deadzone = \"wide\"\n");
  EXPECT_NE(s.message().find("deadzone: must be a number"), std::string::npos)
      << s.message();
  s = ParseError("deadzone = 0.99\n");
  EXPECT_NE(s.message().find("deadzone: must be in [0, 0.95], not 0.99"),
            std::string::npos)
      << s.message();
  s = ParseError("autorepeat_rate = -1\n");
  EXPECT_NE(s.message().find("autorepeat_rate"), std::string::npos) << s.message();
  s = ParseError("require_deadman = 1\n");
  EXPECT_NE(s.message().find("require_deadman: must be true or false"), std::string::npos)
      << s.message();
  s = ParseError("deadman = \"leftx\"\n");
  EXPECT_NE(s.message().find("unknown button 'leftx'"), std::string::npos) << s.message();
  s = ParseError("\n\n[buttons]\na = \"fly\"\n");
  EXPECT_NE(s.message().find("test.toml:4: buttons.a: 'fly' is neither an action"),
            std::string::npos)
      << s.message();
  s = ParseError("[buttons]\nz = \"sit_down\"\n");
  EXPECT_NE(s.message().find("buttons.z: unknown button 'z'"), std::string::npos)
      << s.message();
  s = ParseError("[sticks.left]\nnorth = \"walk_forward\"\n");
  EXPECT_NE(s.message().find("sticks.left.north: unknown direction"), std::string::npos)
      << s.message();
  s = ParseError("[sticks.middle]\nup = \"walk_forward\"\n");
  EXPECT_NE(s.message().find("sticks.middle: unknown stick"), std::string::npos)
      << s.message();
  s = ParseError("[sticks.left]\nup = \"praise\"\n");
  EXPECT_NE(s.message().find("sticks.left.up: 'praise' is not an action"),
            std::string::npos)
      << s.message();
  s = ParseError("[buttons]\nleftshoulder = \"praise\"\n");
  EXPECT_NE(s.message().find("buttons.leftshoulder: is the dead-man button"),
            std::string::npos)
      << s.message();
  s = ParseError("[keyboard]\nctrl-c = \"stop\"\n");
  EXPECT_NE(s.message().find("keyboard.ctrl-c: unknown key"), std::string::npos)
      << s.message();
  s = ParseError("[keyboard]\nww = \"stop\"\n");
  EXPECT_NE(s.message().find("keyboard.ww: unknown key"), std::string::npos)
      << s.message();
  s = ParseError("buttons = 3\n");
  EXPECT_NE(s.message().find("buttons: must be a table"), std::string::npos)
      << s.message();
}

// Mappings from before aibod's Teleop had a Stop set the action a stop sent;
// such a file is refused, naming the field, rather than half obeyed.
TEST(JoyMappingTest, AnOldStopActionIsRefusedNamingTheTeleopStop) {
  for (const char* value : {"\"do_nothing\"", "\"sit_down\"", "3"}) {
    const std::string text =
        "deadzone = 0.3\n# the action a stop sends\nstop_action = " + std::string(value) +
        "\n[buttons]\nback = \"stop\"\n";
    const Status s = ParseError(text);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find("test.toml:3: stop_action: is no longer a field"),
              std::string::npos)
        << s.message();
    EXPECT_NE(s.message().find("Teleop Stop"), std::string::npos) << s.message();
  }
}

TEST(JoyMappingTest, TheDeadmanMayBeMappedWhenNotRequired) {
  StatusOr<JoyMapping> m = ParseJoyMapping(
      "require_deadman = false\n[buttons]\nleftshoulder = \"praise\"\n", "t.toml");
  EXPECT_TRUE(m.ok()) << m.status().ToString();
}

TEST(JoyMappingTest, AMissingFileIsNotFound) {
  StatusOr<JoyMapping> m = LoadJoyMappingFile("/nonexistent/joy.toml");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kNotFound);
  EXPECT_NE(m.status().message().find("/nonexistent/joy.toml"), std::string::npos);
}

TEST(JoyMappingTest, IntentNamesRoundTrip) {
  for (const auto& info : learning::ActionCatalogue()) {
    StatusOr<Intent> i = IntentFromName(info.name);
    ASSERT_TRUE(i.ok()) << info.name;
    EXPECT_EQ(i->kind, IntentKind::kAction);
    EXPECT_EQ(i->action, static_cast<int>(info.id));
    EXPECT_EQ(IntentName(*i), info.name);
  }
  for (const char* word : {"praise", "scold", "episode_done", "stop", "quit"}) {
    StatusOr<Intent> i = IntentFromName(word);
    ASSERT_TRUE(i.ok()) << word;
    EXPECT_EQ(IntentName(*i), word);
  }
  EXPECT_FALSE(IntentFromName("Sit_Down").ok());
}

TEST(JoyMappingTest, ControlNames) {
  for (int b = 0; b < kNumButtons; ++b) {
    StatusOr<Control> c = ControlFromName(ButtonName(b));
    ASSERT_TRUE(c.ok()) << b;
    EXPECT_EQ(*c, (Control{false, b}));
    EXPECT_EQ(ControlName(*c), ButtonName(b));
  }
  EXPECT_EQ(*ControlFromName("righttrigger"), (Control{true, kAxisRightTrigger}));
  EXPECT_FALSE(ControlFromName("lefty").ok());
  EXPECT_EQ(ButtonName(kNumButtons), "");
}

TEST(JoyMappingTest, KeyNames) {
  for (const char* ok : {"w", "1", ".", "~", "up", "escape", "space", "ctrl-a", "ctrl-y"})
    EXPECT_TRUE(IsKeyName(ok)) << ok;
  for (const char* bad : {"", " ", "ww", "ctrl-c", "ctrl-m", "ctrl-z", "ctrl-", "F1"})
    EXPECT_FALSE(IsKeyName(bad)) << bad;
}

}  // namespace
}  // namespace aibo::joy
