// Final evidence weighed by the person's measured consistency
// (RewardOptions::weigh_by_consistency, after Advise), computed by hand.
#include <gtest/gtest.h>

#include <cmath>

#include "learning/learner_config.h"
#include "learning/reward_model.h"

namespace aibo::learning {
namespace {

RewardOptions Weighed() {
  RewardOptions o;
  o.final_key = FinalKey::kTransition;
  o.resolve_by_evidence = true;
  o.confirm_finals = 2;
  o.weigh_by_consistency = true;
  return o;
}

TransitionKey Key(int i) { return TransitionKey{true, 1, 0, static_cast<StateKey>(10 + i)}; }

void Judge(RewardModel* m, int key, int praise, int scold) {
  for (int i = 0; i < praise; ++i) m->RecordFinal(Key(key), true);
  for (int i = 0; i < scold; ++i) m->RecordFinal(Key(key), false);
}

TEST(ConsistencyTest, BeforeAnyDisagreementOnePraiseIsWorthFourFifths) {
  RewardModel m(Weighed());
  // The prior: one disagreement in ten, C = 0.9.
  EXPECT_NEAR(m.Consistency(), 0.9, 1e-12);
  // P(1) = 0.9 < 0.95, P(2) = 0.81 / 0.82 = 0.988: a lead of 2, as confirm_finals.
  EXPECT_EQ(m.LeadToEnd(), 2);
  Judge(&m, 0, 1, 0);
  // Entries judged once say nothing of consistency.
  EXPECT_NEAR(m.Consistency(), 0.9, 1e-12);
  const Reward once = m.Lookup(Key(0));
  EXPECT_EQ(once.kind, RewardKind::kPositiveFinal);
  EXPECT_NEAR(once.value, (0.9 - 0.1) / (0.9 + 0.1), 1e-12);  // 0.8
  EXPECT_FALSE(once.ends);
  EXPECT_NEAR(m.SingleJudgement(false).value, -0.8, 1e-12);
  Judge(&m, 0, 1, 0);
  // Two praises, no disagreement: C = 1 - 1 / 12.
  const double c = 1 - 1.0 / 12;
  EXPECT_NEAR(m.Consistency(), c, 1e-12);
  const Reward twice = m.Lookup(Key(0));
  EXPECT_NEAR(twice.value, (c * c - (1 - c) * (1 - c)) / (c * c + (1 - c) * (1 - c)), 1e-12);
  EXPECT_TRUE(twice.ends);
}

TEST(ConsistencyTest, APersonWhoDisagreesWithThemselvesNeedsALongerLead) {
  RewardModel m(Weighed());
  Judge(&m, 0, 3, 2);  // 5 judgements, 2 in the minority
  Judge(&m, 1, 1, 2);  // 3, 1
  Judge(&m, 2, 2, 0);  // 2, 0
  // 1 - (1 + 3) / (10 + 10) = 0.8; C / (1 - C) = 4: P(2) = 16/17 = 0.941,
  // P(3) = 64/65 = 0.985.
  EXPECT_NEAR(m.Consistency(), 0.8, 1e-12);
  EXPECT_EQ(m.LeadToEnd(), 3);
  const Reward two = m.Lookup(Key(2));
  EXPECT_EQ(two.kind, RewardKind::kPositiveFinal);
  EXPECT_NEAR(two.value, 15.0 / 17, 1e-12);  // (16 - 1) / (16 + 1)
  EXPECT_FALSE(two.ends) << "a lead of 2 no longer ends episodes";
  // The entry that leads by one is worth (4 - 1) / (4 + 1) = 0.6.
  EXPECT_NEAR(m.Lookup(Key(0)).value, 0.6, 1e-12);
  EXPECT_NEAR(m.Lookup(Key(1)).value, -0.6, 1e-12);
  // A third praise: 1 - 4 / 21; the ratio 17/4, P(3) = 0.987: it ends.
  Judge(&m, 2, 1, 0);
  const double c = 1 - 4.0 / 21;
  EXPECT_NEAR(m.Consistency(), c, 1e-12);
  EXPECT_EQ(m.LeadToEnd(), 3);
  EXPECT_TRUE(m.Lookup(Key(2)).ends);
  EXPECT_EQ(m.List().size(), 3u);
  // Removing the entry that disagreed most takes its disagreements away:
  // 1 - (1 + 1) / (10 + 6).
  for (const RewardEntry& e : m.List()) {
    if (e.positive == 3 && e.negative == 2) {
      ASSERT_TRUE(m.Remove(e.id).ok());
    }
  }
  EXPECT_NEAR(m.Consistency(), 1 - 2.0 / 16, 1e-12);
  EXPECT_EQ(m.LeadToEnd(), 2);
}

TEST(ConsistencyTest, TheEstimateIsRebuiltFromSavedEntriesAndOffChangesNothing) {
  RewardModel m(Weighed());
  Judge(&m, 0, 3, 2);
  Judge(&m, 1, 0, 4);
  std::string bytes;
  detail::ByteWriter w(&bytes);
  m.Save(&w);
  RewardModel back(Weighed());
  detail::ByteReader r(bytes);
  ASSERT_TRUE(back.Load(&r).ok());
  EXPECT_NEAR(back.Consistency(), m.Consistency(), 1e-15);
  EXPECT_NEAR(back.Consistency(), 1 - 3.0 / 19, 1e-12);
  EXPECT_EQ(back.Lookup(Key(1)).value, m.Lookup(Key(1)).value);
  // Off: verdicts are worth their full reward and confirm_finals alone decides.
  RewardOptions o = Weighed();
  o.weigh_by_consistency = false;
  RewardModel plain(o);
  Judge(&plain, 0, 3, 2);
  Judge(&plain, 1, 0, 2);
  EXPECT_EQ(plain.Lookup(Key(0)).value, 1.0);
  EXPECT_FALSE(plain.Lookup(Key(0)).ends);
  EXPECT_EQ(plain.Lookup(Key(1)).value, -1.0);
  EXPECT_TRUE(plain.Lookup(Key(1)).ends);
  EXPECT_EQ(plain.LeadToEnd(), 2);
}

TEST(ConsistencyTest, ItNeedsVerdictsDecidedByEvidence) {
  LearnerConfig c;
  c.sensors = {{"Pink_Ball", *Discretizer::Integer(0, 1), {}}};
  c.reward.weigh_by_consistency = true;
  const Status s = ValidateConfig(c);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("needs reward.resolve_by_evidence = true"), std::string::npos)
      << s.message();
  c.reward.resolve_by_evidence = true;
  EXPECT_TRUE(ValidateConfig(c).ok());
  c.reward.final_value = FinalValue::kMean;
  EXPECT_FALSE(ValidateConfig(c).ok());
}

TEST(ConsistencyTest, TheWeightIsTwicePMinusOne) {
  EXPECT_EQ(RewardModel::ConsistencyWeight(0.9, 0), 0.0);
  EXPECT_NEAR(RewardModel::ConsistencyWeight(0.9, 1), 0.8, 1e-12);
  EXPECT_NEAR(RewardModel::ConsistencyWeight(0.75, 2), (9.0 - 1) / (9 + 1), 1e-12);
}

}  // namespace
}  // namespace aibo::learning
