// The thesis's behaviour-sequence task end to end, in-process: after five taught
// examples and ten autonomous episodes with only final feedback, the greedy
// policy performs every pattern exactly from its start state, across 20 seeds;
// the preference baseline fails the same protocol.
#include "experiments/tasks/behaviour_sequence.h"

#include <gtest/gtest.h>

#include "learning/learner_config.h"
#include "learning/thesis_settings.h"

namespace aibo::tasks {
namespace {

ProtocolResult RunProtocol(learning::LearnerKind kind, uint64_t seed) {
  learning::LearnerConfig config = learning::BehaviourSequenceConfig();
  config.kind = kind;
  auto learner = learning::MakeLearner(config, {.seed = seed});
  EXPECT_TRUE(learner.ok());
  auto result = RunBehaviourSequence(**learner, {});
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  return *result;
}

TEST(BehaviourSequenceTest, LearnsBothPatternsAcrossTwentySeeds) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const ProtocolResult r = RunProtocol(learning::LearnerKind::kTd, seed);
    EXPECT_TRUE(r.all_patterns()) << "seed " << seed;
    EXPECT_GE(r.autonomous_successes, 8) << "seed " << seed;
  }
}

TEST(BehaviourSequenceTest, ThePreferenceBaselineCannotLearnIt) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const ProtocolResult r = RunProtocol(learning::LearnerKind::kPreference, seed);
    EXPECT_FALSE(r.all_patterns()) << "seed " << seed;
    for (bool ok : r.greedy_ok) EXPECT_FALSE(ok) << "seed " << seed;
  }
}

}  // namespace
}  // namespace aibo::tasks
