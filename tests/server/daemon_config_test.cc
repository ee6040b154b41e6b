#include "server/daemon_config.h"

#include <gtest/gtest.h>

namespace aibo::server {
namespace {

TEST(ServerDaemonConfigTest, TheDeployExampleParsesAndValidates) {
  DaemonConfig c = DefaultDaemonConfig();
  Status s = LoadDaemonConfigFile(AIBO_DEPLOY_CONFIG, &c);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_TRUE(ValidateDaemonConfig(c).ok()) << ValidateDaemonConfig(c).ToString();
  EXPECT_EQ(c.learner.sensors.size(), 5u);
  EXPECT_EQ(c.learner.actions.size(), 24);
  EXPECT_EQ(c.learner.reward.final_key, learning::FinalKey::kTransition);
  EXPECT_TRUE(c.learner.reward.resolve_by_evidence);
  EXPECT_TRUE(c.learner.reward.skip_revisited_finals);
  EXPECT_EQ(c.learner.reward.rc_key, learning::FinalKey::kTransition);
  EXPECT_EQ(c.learner.fill_unvisited,
            (std::vector<std::string>{"Pink_Ball_D", "Pink_Ball_H", "Distance"}));
  ASSERT_TRUE(c.learner.sensors[1].mask.has_value());
  EXPECT_EQ(c.learner.sensors[1].mask->gate, "Pink_Ball");
  EXPECT_EQ(c.learner.sensors[4].discretizer.radix(), 4);
  EXPECT_EQ(c.learner.sensors[3].discretizer.kind(),
            learning::Discretizer::Kind::kValueMap);
}

TEST(ServerDaemonConfigTest, PrintedConfigReadsBackTheSame) {
  DaemonConfig c = DefaultDaemonConfig();
  ASSERT_TRUE(LoadDaemonConfigFile(AIBO_DEPLOY_CONFIG, &c).ok());
  c.lease_timeout_ms = 321;
  c.ending_feedback_ms = 2500;
  c.learner.fill_unvisited = {"Pink_Ball_D", "Distance"};
  const std::string text = DaemonConfigToToml(c);
  DaemonConfig back = DefaultDaemonConfig();
  Status s = ParseDaemonConfig(text, &back);
  ASSERT_TRUE(s.ok()) << s.ToString() << "\n" << text;
  EXPECT_EQ(DaemonConfigToToml(back), text);
  EXPECT_EQ(back.lease_timeout_ms, 321);
  EXPECT_EQ(back.ending_feedback_ms, 2500);
  EXPECT_EQ(back.learner.fill_unvisited, c.learner.fill_unvisited);
  EXPECT_TRUE(LiveChanges(c, back).empty());
  EXPECT_TRUE(RestartChanges(c, back).empty());
  back.learner.fill_unvisited.pop_back();
  EXPECT_EQ(RestartChanges(c, back), std::vector<std::string>{"learner.fill_unvisited"});
}

TEST(ServerDaemonConfigTest, BadFieldsAreNamed) {
  struct Case {
    const char* toml;
    const char* field;
  };
  const Case cases[] = {
      {"[learner]\nalpha = 1.5\n", "alpha"},
      {"[learner]\nbeta = -1.0\n", "beta"},
      {"[learner]\nmemory_length = 11\n", "memory_length"},
      {"[learner]\nfinal_key = \"maybe\"\n", "final_key"},
      {"[learner]\nfinal_value = \"median\"\n", "final_value"},
      {"[learner]\nfinal_prior = \"one\"\n", "final_prior"},
      {"[learner]\nactions = [\"fly\"]\n", "learner.actions"},
      {"[learner]\nfill_unvisited = \"Pink_Ball\"\n", "learner.fill_unvisited"},
      {"[learner]\nfill_unvisited = [1]\n", "learner.fill_unvisited"},
      {"[learner]\nfill_unvisited = [\"Pink_Ball_D\"]\n", "'Pink_Ball_D'"},
      {"[[learner.sensors]]\nname = \"D\"\nkind = \"edges\"\nmin = 0\nmax = 10\nedges = "
       "[5, 3]\n",
       "learner.sensors[0]"},
      {"[[learner.sensors]]\nname = \"D\"\nkind = \"cubic\"\n",
       "learner.sensors[0].kind"},
      // Refused by the state space, which the learner builds at start.
      {"[[learner.sensors]]\nname = \"D\"\nkind = \"integer\"\nmin = 0\nmax = 1\n"
       "[[learner.sensors]]\nname = \"D\"\nkind = \"integer\"\nmin = 0\nmax = 1\n",
       "learner: sensor 'D' is listed twice"},
      {"lease_timeout_ms = 1\n", "lease_timeout_ms"},
      {"ending_feedback_ms = -1\n", "ending_feedback_ms"},
      {"ending_feedback_ms = \"soon\"\n", "ending_feedback_ms"},
      {"log_level = \"loud\"\n", "log_level"},
      {"listen = 5\n", "listen"},
      {"this is not toml", "config"},
  };
  for (const Case& c : cases) {
    DaemonConfig config = DefaultDaemonConfig();
    Status s = ParseDaemonConfig(c.toml, &config);
    if (s.ok()) s = ValidateDaemonConfig(config);
    EXPECT_FALSE(s.ok()) << c.toml;
    EXPECT_NE(s.message().find(c.field), std::string::npos) << s.ToString();
  }
}

// fill_unvisited over keys too large for 64 bits is refused when the config
// is validated (aibod --print-config), not only when the learner is built.
TEST(ServerDaemonConfigTest, FillingOverHashedKeysIsRefusedByValidation) {
  DaemonConfig c = DefaultDaemonConfig();
  c.learner.sensors.clear();
  for (int i = 0; i < 20; ++i) {
    c.learner.sensors.push_back(
        {"s" + std::to_string(i), *learning::Discretizer::EqualWidth(0, 1, 100), {}});
  }
  c.dreaming.rbf_width.clear();
  c.learner.fill_unvisited = {"s0"};
  Status s = ValidateDaemonConfig(c);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("learner: fill_unvisited needs state keys that fit 64 bits"),
            std::string::npos)
      << s.ToString();
  c.learner.fill_unvisited.clear();
  EXPECT_TRUE(ValidateDaemonConfig(c).ok()) << ValidateDaemonConfig(c).ToString();
}

TEST(ServerDaemonConfigTest, LiveChangesAreListed) {
  DaemonConfig a = DefaultDaemonConfig();
  DaemonConfig b = a;
  b.log_level = "debug";
  b.learner.policy.beta = 9;
  b.learner.td.alpha = 0.5;
  b.listen = "127.0.0.1:1";
  EXPECT_EQ(LiveChanges(a, b), (std::vector<std::string>{"log_level", "learner.beta"}));
  EXPECT_EQ(RestartChanges(a, b), (std::vector<std::string>{"listen", "learner.alpha"}));
  // The reward model's options are read when the learner is built: a reload
  // says they need a restart rather than dropping them silently.
  DaemonConfig c = a;
  c.learner.reward.rc_key = learning::FinalKey::kTransition;
  c.learner.reward.final_value = learning::FinalValue::kMean;
  c.learner.reward.final_prior = 2;
  EXPECT_EQ(RestartChanges(a, c),
            (std::vector<std::string>{"learner.rc_key", "learner.final_value",
                                      "learner.final_prior"}));
  EXPECT_TRUE(LiveChanges(a, c).empty());
}

}  // namespace
}  // namespace aibo::server
