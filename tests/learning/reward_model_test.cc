#include "learning/reward_model.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <string_view>

namespace aibo::learning {
namespace {

TransitionKey T(StateKey prev, int action, StateKey state) {
  return TransitionKey{true, prev, action, state};
}

std::string Saved(const RewardModel& m) {
  std::string bytes;
  detail::ByteWriter w(&bytes);
  m.Save(&w);
  return bytes;
}

// Loads `bytes` into `into`: what Load() returns.
Status LoadInto(RewardModel* into, std::string_view bytes) {
  detail::ByteReader r(bytes);
  return into->Load(&r);
}

TEST(RewardModelTest, RemoteControlStatesEarnTheSmallReward) {
  RewardModel m({.remote_control_reward = 0.2});
  EXPECT_EQ(m.Lookup(T(1, 0, 2)).kind, RewardKind::kNone);
  m.RecordRemoteControl(2);
  const Reward r = m.Lookup(T(7, 3, 2));  // from then on, however it is reached
  EXPECT_EQ(r.kind, RewardKind::kRemoteControl);
  EXPECT_DOUBLE_EQ(r.value, 0.2);
  EXPECT_FALSE(r.final());
}

TEST(RewardModelTest, FinalsComeBeforeRemoteControlAndNegativeBeforePositive) {
  RewardModel m;
  m.RecordRemoteControl(5);
  m.RecordFinal(T(1, 0, 5), true);
  EXPECT_EQ(m.Lookup(T(1, 0, 5)).kind, RewardKind::kPositiveFinal);
  EXPECT_TRUE(m.Lookup(T(1, 0, 5)).final());
  m.RecordFinal(T(1, 0, 5), true);
  m.RecordFinal(T(1, 0, 5), false);
  // The thesis: one scolding outweighs any number of praises.
  EXPECT_EQ(m.Lookup(T(1, 0, 5)).kind, RewardKind::kNegativeFinal);
  EXPECT_DOUBLE_EQ(m.Lookup(T(1, 0, 5)).value, -1.0);
  EXPECT_EQ(m.num_negative(), 1u);
  EXPECT_EQ(m.num_positive(), 0u);
}

TEST(RewardModelTest, EvidenceCountsDecideConflicts) {
  RewardModel m({.resolve_by_evidence = true});
  m.RecordFinal(T(1, 0, 5), true);
  m.RecordFinal(T(1, 0, 5), false);
  EXPECT_EQ(m.Lookup(T(1, 0, 5)).kind,
            RewardKind::kNegativeFinal);  // a tie goes negative
  m.RecordFinal(T(1, 0, 5), true);
  EXPECT_EQ(m.Lookup(T(1, 0, 5)).kind, RewardKind::kPositiveFinal);
  const auto entries = m.List();
  ASSERT_EQ(entries.size(), 1u);
  EXPECT_EQ(entries[0].positive, 2u);
  EXPECT_EQ(entries[0].negative, 1u);
}

TEST(RewardModelTest, MeanValuesWeighFeedbackHeardOnceLessThanFeedbackConfirmed) {
  RewardModel m({.resolve_by_evidence = true,
                 .final_value = FinalValue::kMean,
                 .final_prior = 1.0});
  // One (perhaps mistaken) praise: half a reward, not a whole one.
  m.RecordFinal(T(1, 0, 5), true);
  EXPECT_DOUBLE_EQ(m.Lookup(T(1, 0, 5)).value, 0.5);
  EXPECT_EQ(m.Lookup(T(1, 0, 5)).kind, RewardKind::kPositiveFinal);
  // Nine praises and one scolding: (9 - 1) / (10 + 1).
  for (int i = 0; i < 8; ++i) m.RecordFinal(T(2, 0, 6), true);
  m.RecordFinal(T(2, 0, 6), false);
  m.RecordFinal(T(2, 0, 6), true);
  EXPECT_NEAR(m.Lookup(T(2, 0, 6)).value, 8.0 / 11.0, 1e-12);
  EXPECT_GT(m.Lookup(T(2, 0, 6)).value, m.Lookup(T(1, 0, 5)).value);
  // A tie is worth nothing and, as with evidence counts, is negative: it still
  // ends the episode.
  m.RecordFinal(T(1, 0, 5), false);
  EXPECT_DOUBLE_EQ(m.Lookup(T(1, 0, 5)).value, 0.0);
  EXPECT_EQ(m.Lookup(T(1, 0, 5)).kind, RewardKind::kNegativeFinal);
  m.RecordFinal(T(1, 0, 5), false);
  EXPECT_NEAR(m.Lookup(T(1, 0, 5)).value, -1.0 / 4.0, 1e-12);
  // The listing says what each entry is worth now.
  m.RecordRemoteControl(T(0, 0, 7));
  const auto entries = m.List();
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_NEAR(entries[0].reward, -1.0 / 4.0, 1e-12);
  EXPECT_NEAR(entries[1].reward, 8.0 / 11.0, 1e-12);
  EXPECT_EQ(entries[2].kind, RewardKind::kRemoteControl);
  EXPECT_DOUBLE_EQ(entries[2].reward, 0.2);
  // The rewards scale with r+ and r-.
  RewardModel scaled({.positive_reward = 2.0,
                      .negative_reward = -4.0,
                      .resolve_by_evidence = true,
                      .final_value = FinalValue::kMean,
                      .final_prior = 0.0});
  scaled.RecordFinal(T(1, 0, 5), true);
  EXPECT_DOUBLE_EQ(scaled.Lookup(T(1, 0, 5)).value, 2.0);
  scaled.RecordFinal(T(1, 0, 5), true);
  scaled.RecordFinal(T(1, 0, 5), false);
  EXPECT_DOUBLE_EQ(scaled.Lookup(T(1, 0, 5)).value, 0.0);
  EXPECT_EQ(scaled.Lookup(T(1, 0, 5)).kind, RewardKind::kPositiveFinal);
}

TEST(RewardModelTest, ASingleJudgementIsWorthWhatANewEntryIsWorth) {
  RewardModel verdict;
  EXPECT_DOUBLE_EQ(verdict.SingleJudgement(true).value, 1.0);
  EXPECT_DOUBLE_EQ(verdict.SingleJudgement(false).value, -1.0);
  EXPECT_EQ(verdict.SingleJudgement(false).kind, RewardKind::kNegativeFinal);
  RewardModel mean({.resolve_by_evidence = true,
                    .final_value = FinalValue::kMean,
                    .final_prior = 3.0});
  EXPECT_DOUBLE_EQ(mean.SingleJudgement(true).value, 0.25);
  EXPECT_EQ(mean.SingleJudgement(true).kind, RewardKind::kPositiveFinal);
  mean.RecordFinal(T(1, 0, 5), false);
  EXPECT_DOUBLE_EQ(mean.Lookup(T(1, 0, 5)).value, mean.SingleJudgement(false).value);
}

TEST(RewardModelTest, TransitionKeyedFinalsSeparateHowAStateWasReached) {
  // Andy sat down (state 9) without the ball (from 3) and with it (from 4).
  RewardModel state_keyed;
  state_keyed.RecordFinal(T(3, 1, 9), false);
  EXPECT_EQ(state_keyed.Lookup(T(4, 1, 9)).kind, RewardKind::kNegativeFinal);

  RewardModel m({.final_key = FinalKey::kTransition});
  m.RecordFinal(T(3, 1, 9), false);
  m.RecordFinal(T(4, 1, 9), true);
  EXPECT_EQ(m.Lookup(T(3, 1, 9)).kind, RewardKind::kNegativeFinal);
  EXPECT_EQ(m.Lookup(T(4, 1, 9)).kind, RewardKind::kPositiveFinal);
  EXPECT_EQ(m.Lookup(T(4, 2, 9)).kind, RewardKind::kNone);
  EXPECT_EQ(m.size(), 2u);
}

TEST(RewardModelTest, EntriesCanBeListedAndRemoved) {
  RewardModel m;
  const uint64_t rc = m.RecordRemoteControl(2);
  const uint64_t fin = m.RecordFinal(T(1, 0, 5), false);
  EXPECT_NE(rc, fin);
  EXPECT_EQ(m.RecordRemoteControl(2), rc);  // same state, same entry
  auto list = m.List();
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].id, rc);
  EXPECT_EQ(list[0].remote_control, 2u);
  EXPECT_EQ(list[1].kind, RewardKind::kNegativeFinal);
  ASSERT_TRUE(m.Remove(fin).ok());
  EXPECT_EQ(m.Lookup(T(1, 0, 5)).kind, RewardKind::kNone);
  Status missing = m.Remove(fin);
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  EXPECT_EQ(m.EntriesFor(2).size(), 1u);
}

TEST(RewardModelTest, TransitionKeyedRemoteControlRewardsOnlyTheCommandedStep) {
  RewardModel m({.remote_control_reward = 0.2, .rc_key = FinalKey::kTransition});
  const uint64_t id = m.RecordRemoteControl(T(1, 4, 2));  // sat down where near
  EXPECT_EQ(m.Lookup(T(1, 4, 2)).kind, RewardKind::kRemoteControl);
  // Sitting down where far lands in the same state, but nobody commanded it.
  EXPECT_EQ(m.Lookup(T(3, 4, 2)).kind, RewardKind::kNone);
  EXPECT_EQ(m.Lookup(T(1, 5, 2)).kind, RewardKind::kNone);
  EXPECT_EQ(m.RecordRemoteControl(T(1, 4, 2)), id);
  EXPECT_NE(m.RecordRemoteControl(T(3, 4, 2)), id);
  EXPECT_EQ(m.num_remote_control(), 2u);
  EXPECT_TRUE(m.Rewards(2));
  EXPECT_FALSE(m.Rewards(1));
  const auto entries = m.EntriesFor(2);
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_TRUE(entries[0].keyed_on_transition);
  EXPECT_EQ(entries[0].key.previous, 1u);
  EXPECT_EQ(entries[0].key.action, 4);
  EXPECT_EQ(entries[0].remote_control, 2u);
  EXPECT_EQ(m.EntriesFor(1).size(), 1u);  // as the previous state
  ASSERT_TRUE(m.Remove(id).ok());
  EXPECT_EQ(m.Lookup(T(1, 4, 2)).kind, RewardKind::kNone);
  EXPECT_TRUE(m.Rewards(2));  // the other entry still rewards reaching 2

  // Saved and loaded with their transitions.
  RewardModel copy({.rc_key = FinalKey::kTransition});
  ASSERT_TRUE(LoadInto(&copy, Saved(m)).ok());
  EXPECT_EQ(copy.Fingerprint(), m.Fingerprint());
  EXPECT_EQ(copy.Lookup(T(3, 4, 2)).kind, RewardKind::kRemoteControl);
  EXPECT_EQ(copy.Lookup(T(1, 4, 2)).kind, RewardKind::kNone);
}

TEST(RewardModelTest, SaveAndLoadKeepIdsAndCounts) {
  RewardModel m({.final_key = FinalKey::kTransition});
  m.RecordRemoteControl(2);
  m.RecordFinal(T(3, 1, 9), false);
  m.RecordFinal(T(3, 1, 9), true);
  const std::string bytes = Saved(m);
  RewardModel copy({.final_key = FinalKey::kTransition});
  ASSERT_TRUE(LoadInto(&copy, bytes).ok());
  EXPECT_EQ(copy.Fingerprint(), m.Fingerprint());
  EXPECT_EQ(copy.RecordRemoteControl(77), m.RecordRemoteControl(77));
  const Status short_load =
      LoadInto(&copy, std::string_view(bytes).substr(0, bytes.size() - 3));
  EXPECT_EQ(short_load.code(), StatusCode::kDataLoss);
  EXPECT_EQ(short_load.message(), "reward model is truncated in final entry 0 of 1");
  EXPECT_EQ(copy.size(), 0u);  // cleared, not half loaded
}

TEST(RewardModelTest, LoadNamesWhatIsWrongWithBadBytes) {
  RewardModel m({.final_key = FinalKey::kTransition});
  m.RecordRemoteControl(2);
  m.RecordFinal(T(3, 1, 9), true);
  const std::string bytes = Saved(m);
  auto load = [](std::string_view b) {
    RewardModel copy({.final_key = FinalKey::kTransition});
    return LoadInto(&copy, b);
  };
  ASSERT_TRUE(load(bytes).ok());

  const Status header = load(std::string_view(bytes).substr(0, 5));
  EXPECT_EQ(header.code(), StatusCode::kDataLoss);
  EXPECT_EQ(header.message(), "reward model is truncated in its header");

  // next id (8 bytes), then the remote-control entry count.
  std::string huge = bytes;
  const uint64_t count = 1000000;
  std::memcpy(&huge[8], &count, sizeof count);
  const Status counted = load(huge);
  EXPECT_EQ(counted.code(), StatusCode::kDataLoss);
  EXPECT_NE(counted.message().find("counts 1000000 remote-control entries"),
            std::string::npos)
      << counted.message();

  // The final entry's has_previous byte follows its id, after the remote-control
  // entry (id, state, count: 20 bytes) and the final count.
  std::string malformed = bytes;
  malformed[8 + 8 + 20 + 8 + 8] = 7;
  const Status key = load(malformed);
  EXPECT_EQ(key.code(), StatusCode::kDataLoss);
  EXPECT_EQ(key.message(), "reward model final entry 0 has a malformed transition key");
}

}  // namespace
}  // namespace aibo::learning
