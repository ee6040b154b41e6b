#include "common/toml_keys.h"

#include <gtest/gtest.h>

#include <string>

namespace aibo {
namespace {

TEST(TomlKeysTest, KnownKeysPass) {
  const toml::table t = toml::parse("a = 1\nb = 2\n");
  EXPECT_TRUE(CheckKnownKeys(t, "", {"a", "b", "c"}).ok());
}

TEST(TomlKeysTest, AnUnknownKeyIsNamedWithItsLineAndTheKnownOnes) {
  const toml::table t = toml::parse("a = 1\n\n[sec]\nx = 1\nyy = 2\n");
  const Status top = CheckKnownKeys(t, "", {"a", "sec"});
  EXPECT_TRUE(top.ok()) << top.ToString();
  const Status s = CheckKnownKeys(*t["sec"].as_table(), "sec", {"x", "y"});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "line 5: unknown key 'sec.yy' (known in [sec]: x, y)");
  const Status at_top = CheckKnownKeys(t, "", {"a"});
  EXPECT_EQ(at_top.message(), "line 3: unknown key 'sec' (known at the top: a)");
}

TEST(TomlKeysTest, ALongKeyIsQuotedShort) {
  const std::string key(500, 'k');
  const toml::table t = toml::parse(key + " = 1\n");
  const Status s = CheckKnownKeys(t, "", {"a"});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_LT(s.message().size(), 200u) << s.message();
  EXPECT_NE(s.message().find("..."), std::string::npos);
}

TEST(TomlKeysTest, KnownSectionIsNullWhenAbsentAndRefusesAValue) {
  const toml::table t = toml::parse("a = 1\n[s]\nk = 2\n");
  StatusOr<const toml::table*> absent = KnownSection(t, "none", {"k"});
  ASSERT_TRUE(absent.ok());
  EXPECT_EQ(*absent, nullptr);
  StatusOr<const toml::table*> s = KnownSection(t, "s", {"k"});
  ASSERT_TRUE(s.ok());
  EXPECT_NE(*s, nullptr);
  EXPECT_EQ(KnownSection(t, "a", {}).status().message(), "line 1: 'a' must be a table");
  EXPECT_EQ(KnownSection(t, "s", {"j"}).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace aibo
