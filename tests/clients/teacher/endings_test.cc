#include "clients/teacher/endings.h"

#include <gtest/gtest.h>

#include "aibo/v1/policy.pb.h"

namespace aibo::teacher {
namespace {

namespace v1 = aibo::v1;
using Kind = Verdict::Kind;

TEST(EndingsTest, APositiveEndingIsWrongUnlessTheBehaviourWasComplete) {
  EXPECT_FALSE(WrongEnding(true, Kind::kSuccess, false));
  EXPECT_TRUE(WrongEnding(true, Kind::kContinue, false));
  EXPECT_TRUE(WrongEnding(true, Kind::kFailure, false));
}

TEST(EndingsTest, ANegativeEndingIsWrongUnlessTheActionFailed) {
  EXPECT_FALSE(WrongEnding(false, Kind::kFailure, false));
  EXPECT_TRUE(WrongEnding(false, Kind::kContinue, false));
  EXPECT_TRUE(WrongEnding(false, Kind::kSuccess, false));
}

TEST(EndingsTest, AnActionAboutToBeCorrectedEndsWronglyOnlyAsASuccess) {
  // The judge does not rate it (kContinue): a positive ending completed
  // nothing; a negative one may well be right.
  EXPECT_TRUE(WrongEnding(true, Kind::kContinue, true));
  EXPECT_FALSE(WrongEnding(false, Kind::kContinue, true));
}

TEST(EndingsTest, ThePersonJudgesAnEndingByWhatTheActionDid) {
  using J = EndingJudgement;
  // The behaviour was complete: praise, also when the robot called it a failure
  // (a reversed praise had stored that entry as negative).
  EXPECT_EQ(JudgeEndingOf(true, Kind::kSuccess, false), J::kPraise);
  EXPECT_EQ(JudgeEndingOf(false, Kind::kSuccess, false), J::kPraise);
  // A success claimed too early, or a failed action: scolding.
  EXPECT_EQ(JudgeEndingOf(true, Kind::kContinue, false), J::kScold);
  EXPECT_EQ(JudgeEndingOf(true, Kind::kContinue, true), J::kScold);
  EXPECT_EQ(JudgeEndingOf(true, Kind::kFailure, false), J::kScold);
  EXPECT_EQ(JudgeEndingOf(false, Kind::kFailure, false), J::kScold);
  // An unfinished episode ended at an action the person did not want, though
  // no rule made it a failure: scolding, as for any unfinished episode.
  EXPECT_EQ(JudgeEndingOf(false, Kind::kContinue, false), J::kScold);
  // A negative ending at just the action the person wanted: nothing fits.
  EXPECT_EQ(JudgeEndingOf(false, Kind::kContinue, true), J::kNone);
}

TEST(EndingsTest, AnEndingStaysOpenUntilTheNextEpisodeMakesAStep) {
  // Episode 72 ended; aibod's status once the robot is held still:
  EXPECT_TRUE(EndingStillOpen(72, 73, 0));   // episode 73 has not stepped
  EXPECT_FALSE(EndingStillOpen(72, 73, 1));  // it has: feedback would be 73's
  // Episode 73 ended at its first step before the robot was stopped: aibod
  // would judge 73's ending, not 72's.
  EXPECT_FALSE(EndingStillOpen(72, 74, 0));
}

void Add(v1::ListRewardEntriesReply* r, uint64_t id, v1::RewardKind kind, bool transition,
         uint64_t previous, int action, uint64_t state) {
  v1::RewardEntry* e = r->add_entries();
  e->set_id(id);
  e->set_kind(kind);
  e->set_keyed_on_transition(transition);
  e->set_previous_state(transition ? previous : 0);
  e->set_action_id(transition ? action : -1);
  e->set_state(state);
}

TEST(EndingsTest, FindsTheEntryOfTheLastTransitionAndVerdict) {
  v1::ListRewardEntriesReply r;
  Add(&r, 1, v1::REWARD_KIND_REMOTE_CONTROL, true, 10, 21, 20);
  Add(&r, 2, v1::REWARD_KIND_POSITIVE_FINAL, true, 11, 21, 20);  // other previous
  Add(&r, 3, v1::REWARD_KIND_POSITIVE_FINAL, true, 10, 3, 20);   // other action
  Add(&r, 4, v1::REWARD_KIND_NEGATIVE_FINAL, true, 10, 21, 20);  // other verdict
  Add(&r, 5, v1::REWARD_KIND_POSITIVE_FINAL, true, 10, 21, 20);
  const EndingKey key{10, 21, 20};
  EXPECT_EQ(FindEndingEntry(r, key, true), std::optional<uint64_t>(5));
  EXPECT_EQ(FindEndingEntry(r, key, false), std::optional<uint64_t>(4));
  EXPECT_EQ(FindEndingEntry(r, EndingKey{10, 21, 99}, true), std::nullopt);
  EXPECT_EQ(FindEndingEntry(v1::ListRewardEntriesReply{}, key, true), std::nullopt);
}

TEST(EndingsTest, AStateKeyedEntryMatchesAnyTransitionIntoItsState) {
  v1::ListRewardEntriesReply r;
  Add(&r, 7, v1::REWARD_KIND_NEGATIVE_FINAL, false, 0, -1, 20);
  EXPECT_EQ(FindEndingEntry(r, EndingKey{10, 21, 20}, false), std::optional<uint64_t>(7));
  EXPECT_EQ(FindEndingEntry(r, EndingKey{10, 21, 20}, true), std::nullopt);
  // An entry keyed on the very transition wins over the state's.
  Add(&r, 8, v1::REWARD_KIND_NEGATIVE_FINAL, true, 10, 21, 20);
  EXPECT_EQ(FindEndingEntry(r, EndingKey{10, 21, 20}, false), std::optional<uint64_t>(8));
}

}  // namespace
}  // namespace aibo::teacher
