#include "storage/config_codec.h"

#include <gtest/gtest.h>

#include <tuple>

#include "tests/storage/world.h"

namespace aibo::storage {
namespace {

using learning::LearnerConfig;

TEST(storage_ConfigCodecTest, RoundTripsExactly) {
  LearnerConfig c = testing::TestConfig();
  c.sensors.push_back(
      {"Voice", *learning::Discretizer::ValueMap({{37, 1}}, 0, 2), std::nullopt});
  c.sensors.push_back({"Head_Angle", *learning::Discretizer::Logarithmic(0, 90, 5),
                       learning::SensorMask{"Pink_Ball", 0, 2}});
  c.td.alpha = 0.1 + 0.2;  // not representable in few digits
  c.td.traces.threshold = 1e-4f;
  c.policy.kind = learning::PolicyKind::kEpsilonGreedy;
  c.reward.final_key = learning::FinalKey::kTransition;
  c.reward.resolve_by_evidence = true;
  c.reward.skip_revisited_finals = true;
  c.reward.rc_key = learning::FinalKey::kTransition;
  c.reward.final_value = learning::FinalValue::kMean;
  c.reward.final_prior = 0.1 + 0.2;
  const std::string text = EncodeConfig(c);
  auto parsed = ParseConfig(text);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(EncodeConfig(*parsed), text);
  EXPECT_EQ(parsed->td.alpha, c.td.alpha);
  EXPECT_EQ(parsed->sensors[3].discretizer, c.sensors[3].discretizer);
  EXPECT_EQ(ConfigHash(*parsed), ConfigHash(c));
  EXPECT_TRUE(parsed->reward.skip_revisited_finals);
  EXPECT_EQ(parsed->reward.rc_key, learning::FinalKey::kTransition);
  EXPECT_EQ(parsed->reward.final_value, learning::FinalValue::kMean);
  EXPECT_EQ(parsed->reward.final_prior, c.reward.final_prior);
}

TEST(storage_ConfigCodecTest, ConfigsStoredBeforeSkipRevisitedFinalsReadTheSame) {
  // Off, the option writes no line: a config stored before it existed is
  // byte-identical, so opening such a store sees no change.
  LearnerConfig c = testing::TestConfig();
  const std::string text = EncodeConfig(c);
  EXPECT_EQ(text.find("skip_revisited_finals"), std::string::npos);
  auto parsed = ParseConfig(text);
  ASSERT_TRUE(parsed.ok());
  EXPECT_FALSE(parsed->reward.skip_revisited_finals);
  c.reward.skip_revisited_finals = true;
  ConfigDiff d = DiffConfigs(text, EncodeConfig(c));
  EXPECT_FALSE(d.equal);
  EXPECT_TRUE(d.rederivable);
  EXPECT_EQ(d.field, "reward.skip_revisited_finals");
  std::string bad = EncodeConfig(c);
  bad.replace(bad.find("reward.skip_revisited_finals=1"), 30,
              "reward.skip_revisited_finals=yes");
  auto refused = ParseConfig(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("reward.skip_revisited_finals"),
            std::string::npos);
}

TEST(storage_ConfigCodecTest, FillUnvisitedWritesSensorIndicesOnlyWhenOn) {
  LearnerConfig c = testing::TestConfig();
  const std::string off = EncodeConfig(c);
  EXPECT_EQ(off.find("fill_unvisited"), std::string::npos);
  c.fill_unvisited = {"Distance", "Pink_Ball"};
  const std::string on = EncodeConfig(c);
  const std::string line =
      "fill_unvisited=" + std::to_string(c.sensors.size() - 1) + " 0";
  EXPECT_NE(on.find(line), std::string::npos) << on;
  auto parsed = ParseConfig(on);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(parsed->fill_unvisited, c.fill_unvisited);
  ConfigDiff d = DiffConfigs(off, on);
  EXPECT_FALSE(d.equal);
  EXPECT_TRUE(d.rederivable);
  EXPECT_EQ(d.field, "fill_unvisited");
  std::string bad = on;
  bad.replace(bad.find(line), line.size(), "fill_unvisited=9");
  auto refused = ParseConfig(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("fill_unvisited=9"), std::string::npos)
      << refused.status().message();
}

TEST(storage_ConfigCodecTest, AFeedbackDelayIsWrittenOnlyWhenOnAndRederivable) {
  LearnerConfig c = testing::TestConfig();
  const std::string off = EncodeConfig(c);
  EXPECT_EQ(off.find("feedback_delay"), std::string::npos);
  c.feedback_delay = {200, 2000};
  const std::string on = EncodeConfig(c);
  EXPECT_NE(on.find("feedback_delay.min_ms=200\n"), std::string::npos) << on;
  EXPECT_NE(on.find("feedback_delay.max_ms=2000\n"), std::string::npos) << on;
  auto parsed = ParseConfig(on);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(parsed->feedback_delay.min_ms, 200);
  EXPECT_EQ(parsed->feedback_delay.max_ms, 2000);
  // The log keeps every record's time: a new delay re-derives from it.
  ConfigDiff d = DiffConfigs(off, on);
  EXPECT_FALSE(d.equal);
  EXPECT_TRUE(d.rederivable);
}

TEST(storage_ConfigCodecTest, VerdictFinalValuesWriteNoLineAndMeanOnesAreChecked) {
  LearnerConfig c = testing::TestConfig();
  const std::string text = EncodeConfig(c);
  EXPECT_EQ(text.find("final_value"), std::string::npos);
  EXPECT_EQ(text.find("final_prior"), std::string::npos);
  auto parsed = ParseConfig(text);
  ASSERT_TRUE(parsed.ok());
  EXPECT_EQ(parsed->reward.final_value, learning::FinalValue::kVerdict);
  c.reward.resolve_by_evidence = true;
  c.reward.final_value = learning::FinalValue::kMean;
  c.reward.final_prior = 2;
  const std::string mean = EncodeConfig(c);
  ConfigDiff d = DiffConfigs(EncodeConfig(testing::TestConfig()), mean);
  EXPECT_FALSE(d.equal);
  EXPECT_TRUE(d.rederivable);
  for (auto [from, to, field] :
       {std::tuple{"reward.final_value=mean", "reward.final_value=median",
                   "reward.final_value"},
        std::tuple{"reward.final_prior=2", "reward.final_prior=lots",
                   "reward.final_prior"}}) {
    std::string bad = mean;
    const size_t at = bad.find(from);
    ASSERT_NE(at, std::string::npos) << from << " in\n" << mean;
    bad.replace(at, std::string(from).size(), to);
    auto refused = ParseConfig(bad);
    ASSERT_FALSE(refused.ok()) << to;
    EXPECT_NE(refused.status().message().find(field), std::string::npos)
        << refused.status().message();
  }
  // Mean values without their prior line are refused too, not read as a default.
  std::string no_prior = mean;
  no_prior.erase(no_prior.find("reward.final_prior=2"), 21);
  EXPECT_FALSE(ParseConfig(no_prior).ok());
}

TEST(storage_ConfigCodecTest, HashChangesWithAnyField) {
  LearnerConfig a = testing::TestConfig();
  LearnerConfig b = a;
  b.policy.beta = 9;
  EXPECT_NE(ConfigHash(a), ConfigHash(b));
}

TEST(storage_ConfigCodecTest, ParseNamesTheBadLine) {
  std::string text = EncodeConfig(testing::TestConfig());
  text.replace(text.find("td.alpha="), 9, "td.alpha=x");
  auto parsed = ParseConfig(text);
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.status().message().find("td.alpha"), std::string::npos);
}

TEST(storage_ConfigCodecTest, DiscretizationAndMemoryAreRederivable) {
  LearnerConfig a = testing::TestConfig(3);
  LearnerConfig b = testing::TestConfig(2);
  b.sensors[1].discretizer = *learning::Discretizer::EqualWidth(100, 900, 8);
  ConfigDiff d = DiffConfigs(EncodeConfig(a), EncodeConfig(b));
  EXPECT_FALSE(d.equal);
  EXPECT_TRUE(d.rederivable);
  EXPECT_EQ(d.field, "sensor.1.discretizer");
  EXPECT_TRUE(DiffConfigs(EncodeConfig(a), EncodeConfig(a)).equal);
}

TEST(storage_ConfigCodecTest, ActionSetIsNotRederivableAndTheMessageCounts) {
  LearnerConfig a = testing::TestConfig();
  LearnerConfig b = a;
  std::vector<learning::ActionId> some(a.actions.actions().begin(),
                                       a.actions.actions().begin() + 13);
  b.actions = *learning::ActionSet::Create(some);
  b.memory_length = 1;
  ConfigDiff d = DiffConfigs(EncodeConfig(b), EncodeConfig(a));
  EXPECT_FALSE(d.rederivable);
  EXPECT_EQ(d.field, "actions");
  EXPECT_NE(d.message.find("stored config enables 13 actions"), std::string::npos)
      << d.message;
  EXPECT_NE(d.message.find("new config 24"), std::string::npos) << d.message;
}

TEST(storage_ConfigCodecTest, RenamedSensorIsNotRederivable) {
  LearnerConfig a = testing::TestConfig();
  LearnerConfig b = a;
  b.sensors[0].name = "Ball";
  ConfigDiff d = DiffConfigs(EncodeConfig(a), EncodeConfig(b));
  EXPECT_FALSE(d.rederivable);
  EXPECT_EQ(d.field, "sensor.0.name");
}

}  // namespace
}  // namespace aibo::storage
