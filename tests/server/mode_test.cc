#include "server/mode.h"

#include <gtest/gtest.h>

namespace aibo::server {
namespace {

TEST(ServerModeTest, NamesRoundTrip) {
  for (Mode m :
       {Mode::kIdle, Mode::kTeach, Mode::kOnline, Mode::kCombined, Mode::kOffline}) {
    StatusOr<Mode> back = ModeFromName(ModeName(m));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, m);
  }
}

TEST(ServerModeTest, UnknownNameNamesTheField) {
  StatusOr<Mode> m = ModeFromName("sleepy");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(m.status().message().find("mode"), std::string::npos);
}

TEST(ServerModeTest, PolicyModesNeedARobot) {
  EXPECT_EQ(CheckModeTransition(Mode::kIdle, Mode::kOnline, false, false).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_TRUE(CheckModeTransition(Mode::kIdle, Mode::kOnline, true, false).ok());
  EXPECT_TRUE(CheckModeTransition(Mode::kIdle, Mode::kTeach, false, false).ok());
}

TEST(ServerModeTest, DreamingMustEndBeforeLeavingOffline) {
  EXPECT_EQ(CheckModeTransition(Mode::kOffline, Mode::kTeach, true, true).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_TRUE(CheckModeTransition(Mode::kOffline, Mode::kTeach, true, false).ok());
}

TEST(ServerModeTest, WhoMayDoWhat) {
  EXPECT_TRUE(TakesCommands(Mode::kTeach));
  EXPECT_TRUE(TakesCommands(Mode::kCombined));
  EXPECT_FALSE(TakesCommands(Mode::kOnline));
  EXPECT_FALSE(TakesCommands(Mode::kOffline));
  EXPECT_TRUE(TakesFeedback(Mode::kOnline));
  EXPECT_FALSE(TakesFeedback(Mode::kIdle));
  EXPECT_TRUE(PolicyActs(Mode::kCombined));
  EXPECT_FALSE(PolicyActs(Mode::kTeach));
}

}  // namespace
}  // namespace aibo::server
