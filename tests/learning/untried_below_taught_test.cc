// LearnerConfig::untried_below_taught, computed by hand: where the person has
// commanded, an action whose value is still the initial one ranks below
// every other, by r_rc under the lowest; derived from the reward model, so
// it survives save and load and goes with the command's entry.
#include <gtest/gtest.h>

#include "learning/td_learner.h"
#include "tests/learning/two_states.h"

namespace aibo::learning {
namespace {

using namespace testing;  // NOLINT: the two states and two actions

constexpr ActionId kLook = ActionId::kLookUp;

LearnerConfig Taught(bool on) {
  LearnerConfig c = HandComputed(*ActionSet::Create({kSit, kStand, kLook}));
  c.reward.rc_key = FinalKey::kTransition;
  c.untried_below_taught = on;
  return c;
}

std::unique_ptr<Learner> Make(const LearnerConfig& c) {
  auto l = MakeLearner(c, {.seed = 1});
  EXPECT_TRUE(l.ok()) << l.status().ToString();
  return std::move(l).value();
}

std::vector<float> Values(Learner& l, const double* raw) {
  return *l.QValues(std::span<const double>(raw, 1), {});
}

// The person sits the robot down without the ball, and scolds the result.
void TeachAndScold(Learner& l) {
  ASSERT_TRUE(l.Observe(kNoBall).ok());
  ASSERT_TRUE(l.Command(kSit).ok());
  ASSERT_TRUE(l.Observe(kBall).ok());  // Q(no ball, sit) = 0.5 * 0.2 = 0.1
  ASSERT_TRUE(l.Scold().ok());         // 0.1 + 0.5 * (-1 - 0.2) = -0.5
}

TEST(UntriedBelowTaughtTest, ScoldingATaughtActionLeavesItAboveTheUntriedOnes) {
  auto off = Make(Taught(false));
  TeachAndScold(*off);
  EXPECT_EQ(Values(*off, kNoBall), (std::vector<float>{-0.5f, 0.0f, 0.0f}));
  auto on = Make(Taught(true));
  TeachAndScold(*on);
  // Untried: the lowest (-0.5) minus r_rc (0.2).
  const std::vector<float> v = Values(*on, kNoBall);
  EXPECT_NEAR(v[0], -0.5, 1e-6);
  EXPECT_NEAR(v[1], -0.7, 1e-6);
  EXPECT_NEAR(v[2], -0.7, 1e-6);
  auto e = on->Explain(std::span<const double>(kNoBall, 1), {});
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->greedy, kSit);
  // A state nobody commanded from keeps its values.
  EXPECT_EQ(Values(*on, kBall), (std::vector<float>{0.0f, 0.0f, 0.0f}));
}

TEST(UntriedBelowTaughtTest, TheTargetsBootstrapFromTheRankedValues) {
  auto l = Make(Taught(true));
  TeachAndScold(*l);
  // From the ball, the robot stands and sees no ball: the target bootstraps
  // from max Q(no ball) = -0.5 (sit), not from the untried actions' 0.
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Act(kStand, ActionSource::kPolicy).ok());
  auto r = l->Observe(kNoBall);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->td_error, 0.9 * -0.5, 1e-6);
}

TEST(UntriedBelowTaughtTest, TheRankingSurvivesSaveAndLoadAndGoesWithTheCommandsEntry) {
  auto l = Make(Taught(true));
  TeachAndScold(*l);
  auto copy = Make(Taught(true));
  ASSERT_TRUE(copy->LoadState(l->SaveState()).ok());
  EXPECT_EQ(Values(*copy, kNoBall), Values(*l, kNoBall));
  for (const RewardEntry& e : l->reward_model().List()) {
    if (e.kind == RewardKind::kRemoteControl) {
      ASSERT_TRUE(l->RemoveRewardEntry(e.id).ok());
    }
  }
  EXPECT_EQ(Values(*l, kNoBall), (std::vector<float>{-0.5f, 0.0f, 0.0f}));
  EXPECT_EQ(l->RemoveRewardEntry(999).code(), StatusCode::kNotFound);
}

TEST(UntriedBelowTaughtTest, NeedsTransitionKeyedCommands) {
  LearnerConfig c = Taught(true);
  c.reward.rc_key = FinalKey::kState;
  const Status s = ValidateConfig(c);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("untried_below_taught needs reward.rc_key"),
            std::string::npos)
      << s.ToString();
}

}  // namespace
}  // namespace aibo::learning
