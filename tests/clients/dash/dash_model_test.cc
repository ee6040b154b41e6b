#include "clients/dash/dash_model.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace aibo::dash {
namespace {

using nlohmann::json;

TEST(DashModelTest, SnapshotHoldsTheLatestOfEachKindAndTheRecentLists) {
  FanOut fan;
  DashModel model({.fan_out = &fan, .recent_limit = 2});
  model.Set("status", R"({"mode":"idle"})");
  model.Set("status", R"({"mode":"teach"})");
  model.Append("rewards", "1");
  model.Append("rewards", "2");
  model.Append("rewards", "3");
  const json snap = json::parse(model.Snapshot());
  EXPECT_EQ(snap["status"]["mode"], "teach");
  EXPECT_EQ(snap["rewards"], json::parse("[2, 3]"));
  EXPECT_EQ(model.Get("status"), R"({"mode":"teach"})");
  EXPECT_EQ(model.Get("nothing"), "null");
}

TEST(DashModelTest, EveryUpdateIsPublishedInAnEnvelope) {
  FanOut fan;
  auto sub = fan.Subscribe(10, nullptr);
  DashModel model({.fan_out = &fan, .recent_limit = 5});
  model.Set("policy", R"({"state":"7"})");
  model.Append("faults", R"({"what":"robot_lost"})");
  model.Publish("ping", "{}");
  FanOut::Message m;
  uint64_t dropped = 0;
  ASSERT_TRUE(sub->Pop(&m, &dropped));
  EXPECT_EQ(json::parse(*m), json::parse(R"({"type":"policy","data":{"state":"7"}})"));
  ASSERT_TRUE(sub->Pop(&m, &dropped));
  EXPECT_EQ(json::parse(*m)["type"], "faults");
  ASSERT_TRUE(sub->Pop(&m, &dropped));
  EXPECT_EQ(json::parse(*m)["type"], "ping");
  EXPECT_EQ(json::parse(model.Snapshot()).count("ping"), 0u);
}

TEST(DashModelTest, EmptyModelIsAnEmptyObject) {
  DashModel model({});
  EXPECT_EQ(model.Snapshot(), "{}");
}

TEST(DashModelTest, JsonQuoteEscapes) {
  EXPECT_EQ(json::parse(JsonQuote("a\"b\\c\n\x01")).get<std::string>(), "a\"b\\c\n\x01");
}

}  // namespace
}  // namespace aibo::dash
