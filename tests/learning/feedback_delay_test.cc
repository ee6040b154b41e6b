// The step a delayed praise or scolding judges and the credit the others get
// (LearnerConfig::feedback_delay), computed by hand: the credit alone, then in
// the live learner on the two states (ball / no ball) with a manual clock.
#include "learning/feedback_delay.h"

#include <gtest/gtest.h>

#include <cctype>
#include <string>

#include "learning/clock.h"
#include "learning/td_learner.h"
#include "tests/learning/two_states.h"

namespace aibo::learning {
namespace {

using namespace testing;  // NOLINT: the two states and two actions

constexpr int64_t kMs = 1000;

struct CreditCase {
  const char* what;
  FeedbackDelay delay;
  std::vector<int64_t> arrivals_ms;
  int64_t feedback_ms;
  size_t judged;
  std::vector<double> credit;
};

class DelayCreditTest : public ::testing::TestWithParam<CreditCase> {};

TEST_P(DelayCreditTest, JudgesTheLatestStepWithinTheWindowAndSharesTheCredit) {
  const CreditCase& c = GetParam();
  std::vector<int64_t> arrivals;
  for (int64_t ms : c.arrivals_ms) arrivals.push_back(ms * kMs);
  const DelayCredit got = AssignDelayCredit(c.delay, arrivals, c.feedback_ms * kMs);
  EXPECT_EQ(got.judged, c.judged) << c.what;
  ASSERT_EQ(got.credit.size(), c.credit.size()) << c.what;
  for (size_t k = 0; k < c.credit.size(); ++k) {
    EXPECT_NEAR(got.credit[k], c.credit[k], 1e-12) << c.what << ", step " << k;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, DelayCreditTest,
    ::testing::Values(
        // Window [3000 - 2000, 3000 - 200] = [1000, 2800]: three arrivals,
        // the latest judged.
        CreditCase{"uniform 0.2-2 s", {200, 2000}, {0, 1000, 1900, 2500}, 3000, 3,
                   {0, 1.0 / 3, 1.0 / 3, 1.0 / 3}},
        // 100 ms after the last arrival, too quick to be about it; the one
        // before came 2.9 s earlier, before the window: the robot was there.
        CreditCase{"none within: the state at the window's start", {200, 2000},
                   {0, 2900}, 3000, 0, {1, 0}},
        // A person exactly 1 s late judges the state of 1 s ago.
        CreditCase{"a point delay", {1000, 1000}, {0, 500, 1200, 1800}, 2000, 1,
                   {0, 1, 0, 0}},
        CreditCase{"every step younger than the delay", {200, 2000}, {2900, 2950}, 3000,
                   0, {1, 0}},
        CreditCase{"off: the step the feedback arrives at", {0, 0}, {0, 500, 900}, 1000,
                   2, {0, 0, 1}}),
    [](const ::testing::TestParamInfo<CreditCase>& info) {
      std::string name;
      for (const char* c = info.param.what; *c != 0; ++c) {
        if (std::isalnum(static_cast<unsigned char>(*c))) name += *c;
      }
      return name;
    });

TEST(FeedbackDelayTest, ValidationNamesTheFieldAndTheBounds) {
  EXPECT_TRUE(ValidateFeedbackDelay({200, 2000}, "d").ok());
  EXPECT_TRUE(ValidateFeedbackDelay({0, 0}, "d").ok());
  const Status s = ValidateFeedbackDelay({500, 200}, "feedback_delay_ms");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(),
            "feedback_delay_ms must satisfy 0 <= min <= max <= 10000 ms, got [500, 200]");
  EXPECT_FALSE(ValidateFeedbackDelay({-1, 200}, "d").ok());
  EXPECT_FALSE(ValidateFeedbackDelay({0, 10001}, "d").ok());
}

class DelayedLearnerTest : public ::testing::Test {
 protected:
  std::unique_ptr<Learner> Make(FeedbackDelay delay) {
    LearnerConfig c = HandComputed(*ActionSet::Create({kSit, kStand}));
    c.feedback_delay = delay;
    auto l = MakeLearner(c, {.seed = 1, .clock = &clock_});
    EXPECT_TRUE(l.ok()) << l.status().ToString();
    return std::move(l).value();
  }
  void At(int64_t ms) { clock_.Set(ms * kMs); }
  float Q(Learner& l, const double* raw, ActionId a) {
    auto q = l.QValues(std::span<const double>(raw, 1), {});
    return (*q)[l.actions().IndexOf(a)];
  }
  // No ball at 0; sit, the ball at 500 ms; stand, the ball at 1000; sit, the
  // ball at 1500. Every step the robot's, every reward 0 (Q stays 0).
  void ThreeSteps(Learner& l) {
    At(0);
    ASSERT_TRUE(l.Observe(kNoBall).ok());
    ASSERT_TRUE(l.Act(kSit, ActionSource::kPolicy).ok());
    At(500);
    ASSERT_TRUE(l.Observe(kBall).ok());
    ASSERT_TRUE(l.Act(kStand, ActionSource::kPolicy).ok());
    At(1000);
    ASSERT_TRUE(l.Observe(kBall).ok());
    ASSERT_TRUE(l.Act(kSit, ActionSource::kPolicy).ok());
    At(1500);
    ASSERT_TRUE(l.Observe(kBall).ok());
  }
  ManualClock clock_;
};

TEST_F(DelayedLearnerTest, PraiseJudgesTheStepItsDelayPointsToAndSharesItsCredit) {
  auto l = Make({200, 2000});
  ThreeSteps(*l);
  // Praise at 1600: window [-400, 1400] holds the arrivals at 0, 500 and 1000;
  // the latest, (ball, stand, ball), is judged, one step back; 1/3 each.
  At(1600);
  auto f = l->Praise();
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->steps_back, 1u);
  EXPECT_EQ(f->time_micros, 1600 * kMs);
  ASSERT_EQ(l->reward_model().List().size(), 1u);
  const RewardEntry e = l->reward_model().List()[0];
  EXPECT_EQ(e.key.action, l->actions().IndexOf(kStand));
  EXPECT_EQ(e.kind, RewardKind::kPositiveFinal);
  // The judged transition: Q(ball, stand) = 0 + 0.5 * (1 - 0) = 0.5.
  EXPECT_NEAR(Q(*l, kBall, kStand), 0.5, 1e-6);
  // Its credited neighbour (no ball, sit): 0 + 0.5 * 1/3 * (1 - 0) = 1/6. The
  // first state has no transition; the last step, (ball, sit), after the
  // judged one, keeps its bootstrapped 0 + 0.9 * 0.
  EXPECT_NEAR(Q(*l, kNoBall, kSit), 1.0 / 6, 1e-6);
  EXPECT_NEAR(Q(*l, kBall, kSit), 0.0, 1e-6);
}

TEST_F(DelayedLearnerTest, WithoutADelayThePraiseJudgesTheCurrentStep) {
  auto l = Make({0, 0});
  ThreeSteps(*l);
  At(1600);
  auto f = l->Praise();
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->steps_back, 0u);
  EXPECT_EQ(l->reward_model().List()[0].key.action, l->actions().IndexOf(kSit));
  EXPECT_NEAR(Q(*l, kBall, kSit), 0.5, 1e-6);
  EXPECT_NEAR(Q(*l, kNoBall, kSit), 0.0, 1e-6);
  EXPECT_NEAR(Q(*l, kBall, kStand), 0.0, 1e-6);
}

TEST_F(DelayedLearnerTest, ScoldingLongAfterTheLastArrivalJudgesIt) {
  auto l = Make({200, 2000});
  ThreeSteps(*l);
  // At 4000 the window [2000, 3800] holds no arrival: the robot was at the
  // last one, which takes all the credit.
  At(4000);
  auto f = l->Scold();
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->steps_back, 0u);
  EXPECT_NEAR(Q(*l, kBall, kSit), -0.5, 1e-6);
  EXPECT_NEAR(Q(*l, kBall, kStand), 0.0, 1e-6);
}

TEST_F(DelayedLearnerTest, TheKeptStepsSurviveASavedState) {
  auto live = Make({200, 2000});
  ThreeSteps(*live);
  auto restored = Make({200, 2000});
  ASSERT_TRUE(restored->LoadState(live->SaveState()).ok());
  At(1600);
  ASSERT_TRUE(live->Praise().ok());
  auto f = restored->Praise();
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->steps_back, 1u);
  EXPECT_EQ(restored->Fingerprint(), live->Fingerprint());
  EXPECT_EQ(restored->SaveState(), live->SaveState());
}

}  // namespace
}  // namespace aibo::learning
