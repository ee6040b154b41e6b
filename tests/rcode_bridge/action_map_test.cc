#include "rcode_bridge/action_map.h"

#include <gtest/gtest.h>

#include <string>

namespace aibo::rcode {
namespace {

using learning::ActionId;

std::string AllActions(std::string_view override_line = "") {
  std::string s = "[actions]\n";
  for (const auto& info : learning::ActionCatalogue()) {
    if (!override_line.empty() &&
        override_line.starts_with(std::string(info.name) + " ")) {
      continue;
    }
    s += std::string(info.name) +
         (info.id == ActionId::kDoNothing ? " = \"\"\n" : " = \"PLAY:ACTION:SIT\"\n");
  }
  if (!override_line.empty()) s += std::string(override_line) + "\n";
  return s;
}

TEST(ActionMapTest, DeployedErs210FileMapsAllActions) {
  const auto map = LoadActionMap(AIBO_ACTIONS_ERS210_TOML);
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  EXPECT_EQ(map->CommandFor(ActionId::kDoNothing), std::nullopt);
  EXPECT_EQ(map->CommandFor(ActionId::kSitDown), "PLAY:ACTION:SIT");
  EXPECT_EQ(map->CommandFor(ActionId::kWalkForward), "PLAY:ACTION:WALK:0:200");
  EXPECT_EQ(map->CommandFor(ActionId::kWalkBackwardRight), "PLAY:ACTION:WALK:-135:200");
  EXPECT_EQ(map->CommandFor(ActionId::kTurnRight), "PLAY:ACTION:TURN:-30");
  EXPECT_EQ(map->CommandFor(ActionId::kLookDownLeft), "PLAY:ACTION:MOVE_HEAD:45:-20");
  EXPECT_EQ(map->CommandFor(ActionId::kSearchPinkBall), "PLAY:ACTION:SEARCH:PINK_BALL");
  EXPECT_TRUE(map->CommandFor(ActionId::kSingHappySong)->starts_with("PLAY:MWCID:"));
  for (const auto& info : learning::ActionCatalogue()) {
    if (info.id != ActionId::kDoNothing) {
      EXPECT_TRUE(map->CommandFor(info.id).has_value()) << info.name;
    }
  }
  EXPECT_EQ(map->FeedbackFor(TouchEvent{"Head_Pat"}), Feedback::kPraise);
  EXPECT_EQ(map->FeedbackFor(TouchEvent{"Back_ON"}), Feedback::kScold);
  EXPECT_EQ(map->FeedbackFor(TouchEvent{"Head_Hit"}), Feedback::kNone);
  ASSERT_EQ(map->praise_voice().size(), 2u);
  ASSERT_EQ(map->scold_voice().size(), 2u);
  EXPECT_EQ(map->FeedbackFor(VoiceEvent{map->praise_voice()[0]}), Feedback::kPraise);
  EXPECT_EQ(map->FeedbackFor(VoiceEvent{map->scold_voice()[1]}), Feedback::kScold);
  EXPECT_EQ(map->FeedbackFor(VoiceEvent{37}), Feedback::kNone);  // "Go ahead!"
  EXPECT_EQ(map->TouchSensors(), (std::vector<std::string>{"Head_Pat", "Back_ON"}));
}

TEST(ActionMapTest, UnknownActionIsNamed) {
  const auto map =
      ParseActionMap(AllActions("dance_wildly = \"PLAY:ACTION:SIT\""), "x.toml");
  ASSERT_FALSE(map.ok());
  EXPECT_EQ(map.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(map.status().message().find("x.toml"), std::string::npos);
  EXPECT_NE(map.status().message().find("dance_wildly"), std::string::npos)
      << map.status().message();
}

TEST(ActionMapTest, BadTypeNamesFileAndKey) {
  const auto map = ParseActionMap(AllActions("sit_down = 5"), "x.toml");
  ASSERT_FALSE(map.ok());
  EXPECT_NE(map.status().message().find("x.toml: actions.sit_down: must be a string"),
            std::string::npos)
      << map.status().message();

  const auto voice =
      ParseActionMap(AllActions() + "[feedback]\npraise_voice = [\"x\"]\n", "y.toml");
  ASSERT_FALSE(voice.ok());
  EXPECT_NE(voice.status().message().find("y.toml: feedback.praise_voice"),
            std::string::npos)
      << voice.status().message();
}

TEST(ActionMapTest, OtherErrors) {
  // Missing action.
  std::string text = AllActions();
  text.erase(text.find("look_ahead"));
  auto map = ParseActionMap(text, "m.toml");
  ASSERT_FALSE(map.ok());
  EXPECT_NE(map.status().message().find("actions.look_ahead: missing"), std::string::npos)
      << map.status().message();
  // Command too long for a line.
  map = ParseActionMap(
      AllActions("sit_down = \"PLAY:ACTION:" + std::string(130, 'A') + "\""), "m.toml");
  EXPECT_FALSE(map.ok());
  // Syntax error carries file and line.
  map = ParseActionMap("[actions\n", "s.toml");
  ASSERT_FALSE(map.ok());
  EXPECT_TRUE(map.status().message().starts_with("s.toml:1:")) << map.status().message();
  // Both praise and scold.
  map = ParseActionMap(
      AllActions() + "[feedback]\npraise_voice = [3]\nscold_voice = [3]\n", "f.toml");
  ASSERT_FALSE(map.ok());
  EXPECT_NE(map.status().message().find("both"), std::string::npos);
  // Voice id out of range.
  map = ParseActionMap(AllActions() + "[feedback]\nscold_voice = [70]\n", "f.toml");
  EXPECT_FALSE(map.ok());
  // Missing file.
  EXPECT_EQ(LoadActionMap("/nonexistent/actions.toml").status().code(),
            StatusCode::kNotFound);
}

}  // namespace
}  // namespace aibo::rcode
