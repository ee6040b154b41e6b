// The shipped scenarios that claim the thesis's settings run aibod with exactly
// those settings: each one's [learner], parsed as aibod parses it (over its
// defaults, as aibo-teacher hands it over), encodes to the same configuration
// as learning/thesis_settings.cc's config for that test.
#include <gtest/gtest.h>
#include <toml++/toml.h>

#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "learning/thesis_settings.h"
#include "server/daemon_config.h"
#include "storage/config_codec.h"

namespace aibo::server {
namespace {

// Scenario name -> the thesis's config it claims (andys_test_improved
// deliberately departs from the thesis and is not listed).
std::map<std::string, learning::LearnerConfig> ThesisScenarios() {
  return {{"learning_test", learning::LearningTestConfig()},
          {"behaviour_sequence", learning::BehaviourSequenceConfig()},
          {"andys_test", learning::AndysTestConfig(3)}};
}

TEST(ThesisScenariosTest, EachClaimedScenarioRunsTheThesisSettings) {
  const auto expected = ThesisScenarios();
  std::set<std::string> seen;
  for (const auto& entry : std::filesystem::directory_iterator(AIBO_EXPERIMENTS_DIR)) {
    if (entry.path().extension() != ".toml") continue;
    toml::table scenario;
    try {
      scenario = toml::parse_file(entry.path().string());
    } catch (const toml::parse_error& e) {
      ADD_FAILURE() << entry.path() << ": " << e.description();
      continue;
    }
    const std::string name = scenario["name"].value_or(std::string());
    const auto want = expected.find(name);
    if (want == expected.end()) continue;
    seen.insert(name);
    const toml::table* learner = scenario["learner"].as_table();
    ASSERT_NE(learner, nullptr) << entry.path() << " has no [learner]";
    toml::table only;
    only.insert("learner", *learner);
    std::ostringstream text;
    text << only;
    DaemonConfig config = DefaultDaemonConfig();
    const Status parsed = ParseDaemonConfig(text.str(), &config);
    ASSERT_TRUE(parsed.ok()) << entry.path() << ": " << parsed.ToString();
    EXPECT_EQ(storage::EncodeConfig(config.learner), storage::EncodeConfig(want->second))
        << entry.path() << "'s [learner] is not learning/thesis_settings.cc's " << name;
  }
  for (const auto& [name, config] : expected) {
    EXPECT_TRUE(seen.count(name)) << "no scenario named " << name << " in experiments/";
  }
}

}  // namespace
}  // namespace aibo::server
