#include "clients/teacher/condition.h"

#include <gtest/gtest.h>

namespace aibo::teacher {
namespace {

TEST(ConditionTest, ComparisonsAndOrNot) {
  auto c = Condition::Parse("Pink_Ball == 1 and Pink_Ball_D < 300 or AU_Voice_ID == 37");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(c->Holds({{"Pink_Ball", 1}, {"Pink_Ball_D", 200}}));
  EXPECT_FALSE(c->Holds({{"Pink_Ball", 1}, {"Pink_Ball_D", 400}}));
  EXPECT_TRUE(c->Holds({{"AU_Voice_ID", 37}}));
  auto n = Condition::Parse("not Pink_Ball");
  ASSERT_TRUE(n.ok());
  EXPECT_TRUE(n->Holds({{"Pink_Ball", 0}}));
  EXPECT_FALSE(n->Holds({{"Pink_Ball", 1}}));
  auto ge = Condition::Parse("Distance >= -5.5");
  ASSERT_TRUE(ge.ok()) << ge.status().ToString();
  EXPECT_TRUE(ge->Holds({{"Distance", -5.5}}));
  EXPECT_FALSE(ge->Holds({}));  // a missing variable is no match
}

TEST(ConditionTest, BadTextIsRefusedSayingWhy) {
  auto unknown = Condition::Parse("Ball == 1");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("unknown variable 'Ball'"),
            std::string::npos);
  auto op = Condition::Parse("Pink_Ball =< 1");
  ASSERT_FALSE(op.ok());
  EXPECT_NE(op.status().message().find("operator"), std::string::npos);
  auto num = Condition::Parse("Pink_Ball == one");
  ASSERT_FALSE(num.ok());
  EXPECT_NE(num.status().message().find("'one' is not a number"), std::string::npos);
  EXPECT_FALSE(Condition::Parse("").ok());
  EXPECT_FALSE(Condition::Parse("Pink_Ball == 1 and").ok());
  EXPECT_FALSE(Condition::Parse("Pink_Ball == 1 Distance").ok());
}

}  // namespace
}  // namespace aibo::teacher
