#include "learning/actions.h"

#include <gtest/gtest.h>

namespace aibo::learning {
namespace {

TEST(ActionsTest, CatalogueHasTheThesisTwentyFourInIdOrder) {
  const auto& c = ActionCatalogue();
  ASSERT_EQ(c.size(), 24u);
  for (int i = 0; i < kNumActions; ++i) EXPECT_EQ(static_cast<int>(c[i].id), i);
  EXPECT_EQ(c.front().name, "do_nothing");
  EXPECT_EQ(c.back().name, "look_ahead");
  EXPECT_EQ(ActionName(ActionId::kSitDown), "sit_down");
  EXPECT_EQ(ActionName(ActionId::kSingHappySong), "sing_happy_song");
}

TEST(ActionsTest, NamesRoundTripAndUnknownIsAnError) {
  for (const ActionInfo& info : ActionCatalogue()) {
    auto id = ActionFromName(info.name);
    ASSERT_TRUE(id.ok());
    EXPECT_EQ(*id, info.id);
  }
  auto bad = ActionFromName("fetch_stick");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("fetch_stick"), std::string::npos);
  EXPECT_FALSE(ActionFromInt(24).ok());
  EXPECT_FALSE(ActionFromInt(-1).ok());
}

TEST(ActionsTest, SubsetMapsIdsToDenseColumns) {
  auto set =
      ActionSet::Create({ActionId::kTurnLeft, ActionId::kSitDown, ActionId::kLookAhead});
  ASSERT_TRUE(set.ok());
  EXPECT_EQ(set->size(), 3);
  EXPECT_EQ(set->IndexOf(ActionId::kTurnLeft), 0);
  EXPECT_EQ(set->IndexOf(ActionId::kSitDown), 1);
  EXPECT_EQ(set->IndexOf(ActionId::kLookAhead), 2);
  EXPECT_EQ(set->IndexOf(ActionId::kStandUp), -1);
  EXPECT_EQ(set->at(1), ActionId::kSitDown);
  EXPECT_FALSE(ActionSet::Create({}).ok());
  auto dup = ActionSet::Create({ActionId::kSitDown, ActionId::kSitDown});
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.status().message().find("sit_down"), std::string::npos);
}

}  // namespace
}  // namespace aibo::learning
