// When a learnt final entry ends an episode (RewardOptions::confirm_finals)
// and whether it judges a person's command (finals_judge_commands): in the
// reward model, the live learner and the dream, computed by hand on two
// states (ball / no ball, no memory) and two actions.
#include <gtest/gtest.h>

#include "learning/dreamer.h"
#include "learning/reward_model.h"
#include "learning/td_learner.h"
#include "tests/learning/two_states.h"

namespace aibo::learning {
namespace {

using namespace testing;  // NOLINT: the two states and two actions

LearnerConfig Tiny() { return HandComputed(*ActionSet::Create({kSit, kStand})); }

std::unique_ptr<Learner> Make(const LearnerConfig& c) {
  auto l = MakeLearner(c, {.seed = 1});
  EXPECT_TRUE(l.ok()) << l.status().ToString();
  return std::move(l).value();
}

float Q(Learner& l, const double* raw, ActionId a) {
  auto q = l.QValues(std::span<const double>(raw, 1), {});
  return (*q)[l.actions().IndexOf(a)];
}

// One episode: no ball, the robot (or the person) sits, the ball is seen.
StatusOr<StepResult> SitAndSeeTheBall(Learner& l, ActionSource source) {
  AIBO_RETURN_IF_ERROR(l.Observe(kNoBall).status());
  AIBO_RETURN_IF_ERROR(l.Act(kSit, source));
  return l.Observe(kBall);
}

TEST(FinalEntriesTest, AnEntryEndsEpisodesOnlyOnceItsVerdictLeadsByTheConfirmations) {
  RewardOptions o;
  o.final_key = FinalKey::kTransition;
  o.resolve_by_evidence = true;
  o.confirm_finals = 2;
  RewardModel m(o);
  const TransitionKey t{true, 1, 0, 2};
  m.RecordFinal(t, true);
  EXPECT_EQ(m.Lookup(t).kind, RewardKind::kPositiveFinal);
  EXPECT_FALSE(m.Lookup(t).ends) << "one praise: 1 for, 0 against";
  m.RecordFinal(t, true);
  EXPECT_TRUE(m.Lookup(t).ends) << "2 for, 0 against";
  m.RecordFinal(t, false);
  EXPECT_FALSE(m.Lookup(t).ends) << "2 for, 1 against: a lead of 1";
  EXPECT_FALSE(m.List()[0].ends);
  m.RecordFinal(t, true);
  EXPECT_TRUE(m.Lookup(t).ends) << "3 for, 1 against";
  EXPECT_TRUE(m.List()[0].ends);
  // The thesis (0): any final entry ends the episode.
  o.confirm_finals = 0;
  RewardModel thesis(o);
  thesis.RecordFinal(t, false);
  EXPECT_TRUE(thesis.Lookup(t).ends);
  EXPECT_TRUE(thesis.SingleJudgement(true).ends);
}

TEST(FinalEntriesTest, AnUnconfirmedFinalEntryIsARewardOnAStepTheEpisodeGoesOnFrom) {
  LearnerConfig c = Tiny();
  c.reward.confirm_finals = 2;
  auto l = Make(c);
  ASSERT_TRUE(SitAndSeeTheBall(*l, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Praise().ok());  // (no ball, sit, ball): +1, heard once
  // Q(no ball, sit) = 0.5 * (1 - 0) = 0.5.
  EXPECT_NEAR(Q(*l, kNoBall, kSit), 0.5, 1e-6);
  // (ball, stand, ball) praised too, so the bootstrap below is seen.
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Act(kStand, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Praise().ok());
  EXPECT_NEAR(Q(*l, kBall, kStand), 0.5, 1e-6);

  auto r = SitAndSeeTheBall(*l, ActionSource::kPolicy);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->reward.kind, RewardKind::kPositiveFinal);
  EXPECT_FALSE(r->episode_ended);
  EXPECT_TRUE(l->has_state());
  // Not terminal: delta = 1 + 0.9 * max Q(ball) - Q(no ball, sit)
  //                     = 1 + 0.9 * 0.5 - 0.5 = 0.95.
  EXPECT_NEAR(r->td_error, 0.95, 1e-6);
  EXPECT_NEAR(Q(*l, kNoBall, kSit), 0.5 + 0.5 * 0.95, 1e-6);
  // The person praises the step once more: now confirmed, it ends episodes.
  ASSERT_TRUE(l->Praise().ok());
  auto confirmed = SitAndSeeTheBall(*l, ActionSource::kPolicy);
  ASSERT_TRUE(confirmed.ok());
  EXPECT_TRUE(confirmed->episode_ended);
  EXPECT_EQ(confirmed->outcome, Outcome::kSuccess);
}

TEST(FinalEntriesTest, APersonsCommandIsNotJudgedByALearntFinalEntry) {
  LearnerConfig c = Tiny();
  c.reward.finals_judge_commands = false;
  auto l = Make(c);
  ASSERT_TRUE(SitAndSeeTheBall(*l, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Scold().ok());  // (no ball, sit, ball): -1
  EXPECT_NEAR(Q(*l, kNoBall, kSit), -0.5, 1e-6);
  // The person sits the robot down there: r_rc, and the demonstration goes on.
  auto taught = SitAndSeeTheBall(*l, ActionSource::kPerson);
  ASSERT_TRUE(taught.ok());
  EXPECT_EQ(taught->reward.kind, RewardKind::kRemoteControl);
  EXPECT_FALSE(taught->episode_ended);
  // delta = 0.2 + 0.9 * 0 - (-0.5) = 0.7.
  EXPECT_NEAR(taught->td_error, 0.7, 1e-6);
  EXPECT_NEAR(Q(*l, kNoBall, kSit), -0.5 + 0.5 * 0.7, 1e-6);
  l->EndEpisode(Outcome::kAborted);
  // The robot's own step there is still judged: it ends the episode.
  auto own = SitAndSeeTheBall(*l, ActionSource::kPolicy);
  ASSERT_TRUE(own.ok());
  EXPECT_EQ(own->reward.kind, RewardKind::kNegativeFinal);
  EXPECT_TRUE(own->episode_ended);

  // As in the thesis, the entry ends the person's demonstration too.
  auto thesis = Make(Tiny());
  ASSERT_TRUE(SitAndSeeTheBall(*thesis, ActionSource::kPolicy).ok());
  ASSERT_TRUE(thesis->Scold().ok());
  auto cut = SitAndSeeTheBall(*thesis, ActionSource::kPerson);
  ASSERT_TRUE(cut.ok());
  EXPECT_EQ(cut->reward.kind, RewardKind::kNegativeFinal);
  EXPECT_TRUE(cut->episode_ended);
}

TEST(FinalEntriesTest, TheDreamJudgesAPersonsCommandAsTheLiveLearnerDoes) {
  LearnerConfig c = Tiny();
  c.reward.finals_judge_commands = false;
  auto l = Make(c);
  auto* td = dynamic_cast<TdLearner*>(l.get());
  // Episode 1, the robot's: (no ball, sit, ball), scolded.
  ASSERT_TRUE(SitAndSeeTheBall(*l, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Scold().ok());
  // Episode 2, the person's: the same step, then stand (ball, stand, ball), praised.
  ASSERT_TRUE(SitAndSeeTheBall(*l, ActionSource::kPerson).ok());
  ASSERT_TRUE(l->Command(kStand).ok());
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Praise().ok());
  const std::vector<double> no_ball = {0}, ball = {1};
  std::vector<DreamEpisode> episodes(2);
  episodes[0].start_raw = no_ball;
  episodes[0].steps = {DreamStep{ball, kSit, ActionSource::kPolicy}};
  episodes[0].outcome = Outcome::kFailure;
  episodes[1].start_raw = no_ball;
  episodes[1].steps = {DreamStep{ball, kSit, ActionSource::kPerson},
                       DreamStep{ball, kStand, ActionSource::kPerson}};
  episodes[1].outcome = Outcome::kSuccess;
  DreamOptions options;
  options.threads = 1;
  options.fading_slots = 0;              // no memory to fade
  StateSpace space = td->state_space();  // Encode keeps a cache
  const StateKey s0 = *space.Encode(no_ball, ShortTermMemory(0));
  const int sit = td->actions().IndexOf(kSit);
  auto dreamt_sit = [&](const RewardModel& reward) {
    auto d = Dream(td->state_space(), reward, c.td, *td->q_table(), episodes, options);
    EXPECT_TRUE(d.ok()) << d.status().ToString();
    return d->table.Find(s0)[sit];
  };
  // Judged as the robot's, both episodes say -1: the dream drives it there.
  RewardModel judging = td->reward_model();
  RewardOptions o = judging.options();
  o.finals_judge_commands = true;
  judging.set_options(o);
  EXPECT_NEAR(dreamt_sit(judging), -1.0, 1e-3);
  // Not judged, the person's sit earns 0.2 + 0.9 Q(ball, stand) > 0 in one
  // of the two: the dreamt value lies between -1 and that.
  const float kept = dreamt_sit(td->reward_model());
  EXPECT_GT(kept, -0.5);
  EXPECT_LT(kept, 0.2 + 0.9 * 1.0);
}

TEST(FinalEntriesTest, EpisodesThatWentOnPastAScoldedStepToPraiseOutvoteIt) {
  LearnerConfig c = Tiny();
  c.reward.confirm_finals = 2;  // so the once-scolded step does not end episode 2
  c.reward.count_passages = true;
  auto l = Make(c);
  ASSERT_TRUE(SitAndSeeTheBall(*l, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Scold().ok());  // (no ball, sit, ball): negative 1
  // Episode 2 sits there too, goes on, stands, and is praised.
  auto passed = SitAndSeeTheBall(*l, ActionSource::kPolicy);
  ASSERT_TRUE(passed.ok());
  EXPECT_EQ(passed->reward.kind, RewardKind::kNegativeFinal);
  EXPECT_FALSE(passed->episode_ended);
  ASSERT_TRUE(l->Act(kStand, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Praise().ok());
  bool found = false;
  for (const RewardEntry& e : l->reward_model().List()) {
    if (!(e.key.action == 0 && e.key.has_previous)) continue;  // the sit entry
    found = true;
    EXPECT_EQ(e.negative, 1u);
    EXPECT_EQ(e.passed_to_praise, 1u);
    EXPECT_EQ(e.kind, RewardKind::kNone) << "1 scolding, 1 passage on to praise";
  }
  EXPECT_TRUE(found);
  // The next time the robot sits there, the step is no final state.
  auto again = SitAndSeeTheBall(*l, ActionSource::kPolicy);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->reward.kind, RewardKind::kNone);
  // The counts are saved with the learner.
  auto copy = Make(c);
  ASSERT_TRUE(copy->LoadState(l->SaveState()).ok());
  EXPECT_EQ(copy->reward_model().Fingerprint(), l->reward_model().Fingerprint());
  EXPECT_EQ(copy->reward_model().List()[0].passed_to_praise +
                copy->reward_model().List()[1].passed_to_praise,
            1u);
  // Without the option the scolding stands.
  c.reward.count_passages = false;
  auto thesis = Make(c);
  ASSERT_TRUE(SitAndSeeTheBall(*thesis, ActionSource::kPolicy).ok());
  ASSERT_TRUE(thesis->Scold().ok());
  ASSERT_TRUE(SitAndSeeTheBall(*thesis, ActionSource::kPolicy).ok());
  ASSERT_TRUE(thesis->Act(kStand, ActionSource::kPolicy).ok());
  ASSERT_TRUE(thesis->Observe(kBall).ok());
  ASSERT_TRUE(thesis->Praise().ok());
  auto still = SitAndSeeTheBall(*thesis, ActionSource::kPolicy);
  ASSERT_TRUE(still.ok());
  EXPECT_EQ(still->reward.kind, RewardKind::kNegativeFinal);
}

TEST(FinalEntriesTest, PassagesAreCountedOncePerEpisodeAndNeedEvidenceCounts) {
  RewardOptions o;
  o.final_key = FinalKey::kTransition;
  o.resolve_by_evidence = true;
  o.count_passages = true;
  RewardModel m(o);
  const TransitionKey t{true, 1, 0, 2};
  m.RecordFinal(t, false);
  m.RecordFinal(t, false);
  const uint64_t h = m.FinalKeyHash(t);
  const uint64_t twice[] = {h, h};
  m.RecordPassages(twice, /*judged=*/0, /*praised=*/true);
  EXPECT_EQ(m.List()[0].passed_to_praise, 1u);
  EXPECT_EQ(m.Lookup(t).kind, RewardKind::kNegativeFinal) << "2 scoldings, 1 passage";
  m.RecordPassages(twice, 0, true);
  m.RecordPassages(twice, /*judged=*/h, true);  // judged there: no passage
  EXPECT_EQ(m.Lookup(t).kind, RewardKind::kNone) << "2 scoldings, 2 passages";
  m.RecordPassages(twice, 0, /*praised=*/false);
  EXPECT_EQ(m.List()[0].passed_to_scolding, 1u);
  LearnerConfig c = Tiny();
  c.reward.resolve_by_evidence = false;
  c.reward.count_passages = true;
  EXPECT_EQ(ValidateConfig(c).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace aibo::learning
