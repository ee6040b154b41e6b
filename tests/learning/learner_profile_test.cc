// The learner profiles: what each fixes, which sensors they fill along, and
// that the thesis profile with a test's own alpha, beta, r_rc and instant
// learning is that test's thesis learner (thesis_settings.h).
#include "learning/learner_profile.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "learning/thesis_settings.h"

namespace aibo::learning {
namespace {

auto Gave(std::vector<std::string_view> keys) {
  return [keys](std::string_view key) {
    return std::find(keys.begin(), keys.end(), key) != keys.end();
  };
}

TEST(LearnerProfileTest, NamesReadBackAndUnknownOnesAreRefused) {
  for (LearnerProfile p :
       {LearnerProfile::kRecommended, LearnerProfile::kThesis, LearnerProfile::kCustom}) {
    EXPECT_EQ(*LearnerProfileFromName(LearnerProfileName(p)), p);
  }
  const Status s = LearnerProfileFromName("best").status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("'best'"), std::string::npos) << s.ToString();
}

TEST(LearnerProfileTest, EachProfileFixesItsKeysAndCustomNone) {
  EXPECT_FALSE(FixedByProfile(LearnerProfile::kRecommended, "beta").ok());
  EXPECT_FALSE(FixedByProfile(LearnerProfile::kRecommended, "confirm_finals").ok());
  // The task is never fixed.
  for (const char* task :
       {"kind", "memory_length", "actions", "sensors", "fill_unvisited"}) {
    EXPECT_TRUE(FixedByProfile(LearnerProfile::kRecommended, task).ok()) << task;
  }
  // The thesis varied these per test.
  for (const char* own : {"alpha", "beta", "r_rc", "instant_replays"}) {
    EXPECT_TRUE(FixedByProfile(LearnerProfile::kThesis, own).ok()) << own;
  }
  EXPECT_FALSE(FixedByProfile(LearnerProfile::kThesis, "final_key").ok());
  EXPECT_TRUE(LearnerProfileKeys(LearnerProfile::kCustom).empty());
  const Status s = FixedByProfile(LearnerProfile::kRecommended, "alpha");
  EXPECT_NE(s.message().find("learner.alpha is fixed by profile \"recommended\""),
            std::string::npos)
      << s.ToString();
}

TEST(LearnerProfileTest, TheRecommendedFillTakesEverySensorInTheTasksOrder) {
  LearnerConfig c = AndysTestConfig();
  EXPECT_EQ(FillSensors(c),
            (std::vector<std::string>{"Pink_Ball", "Pink_Ball_D", "Pink_Ball_H",
                                      "AU_Voice_ID", "Distance"}));
}

TEST(LearnerProfileTest, TheThesisProfileWithATestsOwnValuesIsThatTestsLearner) {
  struct Case {
    const char* name;
    LearnerConfig thesis;
  };
  for (const Case& t : {Case{"learning test", LearningTestConfig()},
                        Case{"behaviour sequence", BehaviourSequenceConfig()},
                        Case{"Andy's test", AndysTestConfig()}}) {
    SCOPED_TRACE(t.name);
    LearnerConfig c = t.thesis;
    // Whatever the mechanisms were set to, the profile restores the thesis's.
    c.reward.final_key = FinalKey::kTransition;
    c.reward.confirm_finals = 5;
    c.fill_unvisited = {"Pink_Ball"};
    ApplyProfile(LearnerProfile::kThesis,
                 Gave({"alpha", "beta", "r_rc", "instant_replays"}), &c);
    EXPECT_EQ(c.td.alpha, t.thesis.td.alpha);
    EXPECT_EQ(c.td.gamma, t.thesis.td.gamma);
    EXPECT_EQ(c.td.lambda, t.thesis.td.lambda);
    EXPECT_EQ(c.td.instant_replays, t.thesis.td.instant_replays);
    EXPECT_EQ(c.policy.beta, t.thesis.policy.beta);
    EXPECT_EQ(c.reward.remote_control_reward, t.thesis.reward.remote_control_reward);
    EXPECT_EQ(c.reward.final_key, t.thesis.reward.final_key);
    EXPECT_EQ(c.reward.rc_key, t.thesis.reward.rc_key);
    EXPECT_EQ(c.reward.resolve_by_evidence, t.thesis.reward.resolve_by_evidence);
    EXPECT_EQ(c.reward.skip_revisited_finals, t.thesis.reward.skip_revisited_finals);
    EXPECT_EQ(c.reward.confirm_finals, t.thesis.reward.confirm_finals);
    EXPECT_EQ(c.reward.finals_judge_commands, t.thesis.reward.finals_judge_commands);
    EXPECT_EQ(c.fill_unvisited, t.thesis.fill_unvisited);
  }
}

TEST(LearnerProfileTest, ASpaceTooLargeForNeighboursIsFilledAlongNothingNotRefused) {
  LearnerConfig c = AndysTestConfig();
  c.sensors.clear();
  for (int i = 0; i < 20; ++i) {
    c.sensors.push_back(
        {"s" + std::to_string(i), *Discretizer::EqualWidth(0, 1, 100), {}});
  }
  ApplyProfile(LearnerProfile::kRecommended, Gave({}), &c);
  EXPECT_TRUE(c.fill_unvisited.empty());
  auto learner = MakeLearner(c, {});
  EXPECT_TRUE(learner.ok()) << learner.status().ToString();
}

TEST(LearnerProfileTest, TheRecommendedProfileKeepsTheTaskAndItsOwnFill) {
  LearnerConfig c = AndysTestConfig(2);
  c.td.alpha = 0.9;
  c.policy.beta = 3;
  ApplyProfile(LearnerProfile::kRecommended, Gave({}), &c);
  EXPECT_EQ(c.memory_length, 2);
  EXPECT_EQ(c.sensors.size(), 5u);
  EXPECT_EQ(c.td.alpha, 0.3);
  EXPECT_EQ(c.policy.beta, 50);
  EXPECT_EQ(c.reward.confirm_finals, 2);
  EXPECT_FALSE(c.reward.finals_judge_commands);
  EXPECT_EQ(c.fill_unvisited, FillSensors(c));
  c.fill_unvisited = {"Distance"};
  ApplyProfile(LearnerProfile::kRecommended, Gave({"fill_unvisited"}), &c);
  EXPECT_EQ(c.fill_unvisited, std::vector<std::string>{"Distance"});
  EXPECT_TRUE(ValidateConfig(c).ok());
  DreamOptions d;
  d.rbf = true;
  ApplyDreamProfile(LearnerProfile::kRecommended, &d);
  EXPECT_FALSE(d.rbf);
  EXPECT_TRUE(d.model_replay);
}

}  // namespace
}  // namespace aibo::learning
