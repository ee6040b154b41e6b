#include "learning/td_learner.h"

#include <gtest/gtest.h>

#include <cmath>

#include "learning/preference_learner.h"
#include "learning/thesis_settings.h"
#include "tests/learning/two_states.h"

namespace aibo::learning {
namespace {

using namespace testing;  // NOLINT: the two states and two actions

// Two states (ball / no ball, no memory) and two actions: small enough to
// compute every update by hand from the thesis's formulas.
LearnerConfig TinyConfig(Algorithm algorithm) {
  LearnerConfig c;
  c.sensors = {{"Pink_Ball", *Discretizer::Integer(0, 1), {}}};
  c.actions = *ActionSet::Create({kSit, kStand});
  c.memory_length = 0;
  c.td.algorithm = algorithm;
  c.td.alpha = 0.3;
  c.td.gamma = 0.95;
  c.td.lambda = 0.9;
  c.td.instant_replays = 0;
  c.reward.remote_control_reward = 0.2;
  return c;
}

std::unique_ptr<Learner> Make(const LearnerConfig& c, uint64_t seed = 1) {
  auto l = MakeLearner(c, {.seed = seed});
  EXPECT_TRUE(l.ok()) << l.status().ToString();
  return std::move(l).value();
}

float Q(Learner& l, const double* raw, ActionId a) {
  auto q = l.QValues(std::span<const double>(raw, 1), {});
  return (*q)[l.actions().IndexOf(a)];
}

// s0 --sit (person)--> s1 --stand (person)--> s0, then praise.
void TeachTwoSteps(Learner& l, bool praise) {
  ASSERT_TRUE(l.Observe(kNoBall).ok());
  ASSERT_TRUE(l.Command(kSit).ok());
  auto r1 = l.Observe(kBall);
  ASSERT_TRUE(r1.ok());
  EXPECT_EQ(r1->reward.kind, RewardKind::kRemoteControl);
  ASSERT_TRUE(l.Command(kStand).ok());
  ASSERT_TRUE(l.Observe(kNoBall).ok());
  if (praise) {
    ASSERT_TRUE(l.Praise().ok());
  }
}

TEST(TdLearnerTest, WatkinsQLambdaUpdatesMatchHandComputation) {
  auto l = Make(TinyConfig(Algorithm::kWatkinsQ));
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Command(kSit).ok());
  auto first = l->Observe(kBall);
  ASSERT_TRUE(first.ok());
  EXPECT_NEAR(first->td_error, 0.2, 1e-7);
  EXPECT_NEAR(Q(*l, kNoBall, kSit), 0.06, 1e-7);
  ASSERT_TRUE(l->Command(kStand).ok());
  auto second = l->Observe(kNoBall);
  ASSERT_TRUE(second.ok());
  EXPECT_NEAR(second->td_error, 0.257, 1e-6);
  // Step 1: delta = 0.2 + 0.95*0 - 0;  Q(s0,sit) = 0.3*0.2 = 0.06.
  // Step 2: delta = 0.2 + 0.95*max Q(s0) - 0 = 0.257; e(s0,sit) = 0.855.
  EXPECT_NEAR(Q(*l, kBall, kStand), 0.3 * 0.257, 1e-6);
  EXPECT_NEAR(Q(*l, kNoBall, kSit), 0.06 + 0.3 * 0.257 * 0.855, 1e-6);
  // Praise: s0 becomes a positive final state; the last transition is learnt as
  // final (delta = 1 - 0), through the same traces.
  auto fb = l->Praise();
  ASSERT_TRUE(fb.ok());
  EXPECT_EQ(fb->reward.kind, RewardKind::kPositiveFinal);
  EXPECT_TRUE(fb->learnt_transition);
  EXPECT_NEAR(Q(*l, kBall, kStand), 0.3, 1e-6);
  EXPECT_NEAR(Q(*l, kNoBall, kSit), 0.06 + 0.3 * 1.0 * 0.855, 1e-6);
  EXPECT_FALSE(l->has_state());
  EXPECT_EQ(l->episode(), 2u);
}

TEST(TdLearnerTest, SarsaLambdaUpdatesMatchHandComputation) {
  auto l = Make(TinyConfig(Algorithm::kSarsa));
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Command(kSit).ok());
  ASSERT_TRUE(l->Observe(kBall).ok());
  EXPECT_EQ(Q(*l, kNoBall, kSit), 0.0f);  // waits for the next action
  ASSERT_TRUE(l->Command(kStand).ok());
  // delta = 0.2 + 0.95*Q(s1,stand) - Q(s0,sit) = 0.2.
  EXPECT_NEAR(Q(*l, kNoBall, kSit), 0.06, 1e-7);
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());
  // delta = 0.2 + 0.95*Q(s0,sit) - Q(s1,stand) = 0.257, through e(s0,sit) = 0.855.
  EXPECT_NEAR(Q(*l, kBall, kStand), 0.3 * 0.257, 1e-6);
  EXPECT_NEAR(Q(*l, kNoBall, kSit), 0.06 + 0.3 * 0.257 * 0.855, 1e-6);
  auto* td = dynamic_cast<TdLearner*>(l.get());
  ASSERT_NE(td, nullptr);
  // Mixed-radix keys with no memory: s0 = 0, s1 = 1; columns: sit 0, stand 1.
  EXPECT_EQ(td->traces().size(), 2u);
  EXPECT_NEAR(td->traces().Get(1, 1), 1.0, 1e-7);
  EXPECT_NEAR(td->traces().Get(0, 0), 0.855, 1e-6);
}

TEST(TdLearnerTest, WatkinsCutsTracesAfterANonGreedyAction) {
  auto l = Make(TinyConfig(Algorithm::kWatkinsQ));
  TeachTwoSteps(*l, false);
  l->EndEpisode();  // Q(s0): sit > stand = 0; Q(s1): stand > sit = 0; no final states
  auto* td = dynamic_cast<TdLearner*>(l.get());
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());  // greedy in s0
  ASSERT_TRUE(l->Observe(kBall).ok());
  EXPECT_EQ(td->traces().size(), 1u);
  ASSERT_TRUE(l->Command(kSit).ok());  // a person overrides with a non-greedy action
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  EXPECT_EQ(td->traces().size(), 1u);  // the trace of (s0, sit) was cut
  EXPECT_EQ(td->traces().Get(l->current_state(), 0), 0.0f);
  ASSERT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());  // greedy: traces survive
  ASSERT_TRUE(l->Observe(kBall).ok());
  EXPECT_EQ(td->traces().size(), 2u);

  // SARSA never cuts.
  auto s = Make(TinyConfig(Algorithm::kSarsa));
  TeachTwoSteps(*s, false);
  s->EndEpisode();
  ASSERT_TRUE(s->Observe(kNoBall).ok());
  ASSERT_TRUE(s->Act(kStand, ActionSource::kPolicy).ok());
  ASSERT_TRUE(s->Observe(kBall).ok());
  ASSERT_TRUE(s->Act(kSit, ActionSource::kPolicy).ok());
  ASSERT_TRUE(s->Observe(kNoBall).ok());
  ASSERT_TRUE(s->Act(kSit, ActionSource::kPolicy).ok());
  EXPECT_EQ(dynamic_cast<TdLearner*>(s.get())->traces().size(), 2u);
}

TEST(TdLearnerTest, PraiseWhileTheNextActionRunsEqualsPraiseBeforeIt) {
  auto before = Make(TinyConfig(Algorithm::kWatkinsQ));
  auto during = Make(TinyConfig(Algorithm::kWatkinsQ));
  TeachTwoSteps(*before, false);
  TeachTwoSteps(*during, false);
  ASSERT_TRUE(before->Praise().ok());
  ASSERT_TRUE(during->Act(kSit, ActionSource::kPolicy).ok());  // already running
  ASSERT_TRUE(during->Praise().ok());
  EXPECT_NEAR(Q(*before, kNoBall, kSit), Q(*during, kNoBall, kSit), 1e-6);
  EXPECT_NEAR(Q(*before, kBall, kStand), Q(*during, kBall, kStand), 1e-6);
}

TEST(TdLearnerTest, ReachingAKnownFinalStateEndsTheEpisode) {
  auto l = Make(TinyConfig(Algorithm::kWatkinsQ));
  TeachTwoSteps(*l, true);  // s0 is a positive final state
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Act(kStand, ActionSource::kPolicy).ok());
  auto r = l->Observe(kNoBall);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->episode_ended);
  EXPECT_EQ(r->outcome, Outcome::kSuccess);
  EXPECT_EQ(r->reward.kind, RewardKind::kPositiveFinal);
  EXPECT_FALSE(l->has_state());
  EXPECT_EQ(l->Choose().status().code(), StatusCode::kFailedPrecondition);
}

TEST(TdLearnerTest, InstantLearningLinksCauseAndEffectOnTheFirstExample) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.td.instant_replays = 3;
  auto with = Make(c);
  auto without = Make(TinyConfig(Algorithm::kWatkinsQ));
  for (Learner* l : {with.get(), without.get()}) {
    ASSERT_TRUE(l->Observe(kNoBall).ok());
    ASSERT_TRUE(l->Command(kSit).ok());
    ASSERT_TRUE(l->Observe(kBall).ok());
    ASSERT_TRUE(l->Praise().ok());
  }
  // Without replays: 0.06 after the command, then the final correction
  // 0.3 * (1 - 0.2) gives 0.3. With three: each replay moves 30% of the way to
  // its target (0.2 after the command, +1 after the praise).
  EXPECT_NEAR(Q(*without, kNoBall, kSit), 0.3, 1e-6);
  double q = 0.06;
  for (int i = 0; i < 3; ++i) q += 0.3 * (0.2 - q);
  q += 0.3 * (1.0 - 0.2);
  for (int i = 0; i < 3; ++i) q += 0.3 * (1.0 - q);
  EXPECT_NEAR(Q(*with, kNoBall, kSit), q, 1e-5);
  EXPECT_GT(Q(*with, kNoBall, kSit), Q(*without, kNoBall, kSit));
  auto row = with->QValues(kNoBall, {});
  EXPECT_EQ(ArgMax(*row), with->actions().IndexOf(kSit));
}

TEST(TdLearnerTest, BadEventsAreRefusedAndChangeNothing) {
  auto l = Make(TinyConfig(Algorithm::kWatkinsQ));
  EXPECT_EQ(l->Command(kSit).code(), StatusCode::kFailedPrecondition);  // no state yet
  EXPECT_EQ(l->Praise().status().code(), StatusCode::kFailedPrecondition);
  const double nan[] = {std::nan("")};
  auto r = l->Observe(nan);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("Pink_Ball"), std::string::npos);
  EXPECT_FALSE(l->has_state());
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  Status s = l->Command(ActionId::kLieDown);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("lie_down"), std::string::npos);
  ASSERT_TRUE(l->Command(kSit).ok());
  EXPECT_EQ(l->Command(kStand).code(), StatusCode::kFailedPrecondition);  // still running
  auto q = l->QValues(kNoBall, std::vector<ActionId>{kSit});
  EXPECT_EQ(q.status().code(), StatusCode::kInvalidArgument);  // memory longer than 0
}

TEST(TdLearnerTest, InterruptLearnsNothingAcrossTheGap) {
  auto l = Make(TinyConfig(Algorithm::kWatkinsQ));
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Command(kSit).ok());
  l->Interrupt();              // robot lost while sitting down
  auto r = l->Observe(kBall);  // robot back
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->transition);
  EXPECT_EQ(Q(*l, kNoBall, kSit), 0.0f);
  EXPECT_EQ(l->reward_model().size(), 0u);
}

TEST(TdLearnerTest, ExplainNamesActionsMemoryAndRewards) {
  LearnerConfig c = BehaviourSequenceConfig();
  auto l = Make(c);
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Command(ActionId::kWalkBackward).ok());
  ASSERT_TRUE(l->Observe(kBall).ok());
  auto e = l->Explain();
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->memory, std::vector<ActionId>{ActionId::kWalkBackward});
  ASSERT_EQ(e->rewards.size(), 1u);
  EXPECT_EQ(e->rewards[0].kind, RewardKind::kRemoteControl);
  EXPECT_NE(e->text.find("walk_backward"), std::string::npos);
  EXPECT_NE(e->text.find("remote_control"), std::string::npos);
  EXPECT_DOUBLE_EQ(e->rewards[0].reward, c.reward.remote_control_reward);
  EXPECT_NE(e->text.find("remote_control worth 0.1"), std::string::npos) << e->text;
  auto before = l->Explain(kBall, {});
  ASSERT_TRUE(before.ok());
  EXPECT_EQ(before->greedy, ActionId::kWalkBackward);
}

// A state named by its key (as reward entries print it) is explained as the
// same state given by its sensors and memory.
TEST(TdLearnerTest, ExplainByKeyIsExplainByTheSameSensorsAndMemory) {
  auto l = Make(BehaviourSequenceConfig());
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Command(ActionId::kWalkBackward).ok());
  ASSERT_TRUE(l->Observe(kBall).ok());
  auto now = l->Explain();
  ASSERT_TRUE(now.ok());
  auto by_key = l->Explain(now->state);
  ASSERT_TRUE(by_key.ok()) << by_key.status().ToString();
  const ActionId memory[] = {ActionId::kWalkBackward};
  auto by_raw = l->Explain(kBall, memory);
  ASSERT_TRUE(by_raw.ok());
  for (const auto* e : {&*by_key, &*by_raw}) {
    EXPECT_EQ(e->state, now->state);
    EXPECT_EQ(e->bins, now->bins);
    EXPECT_EQ(e->memory, now->memory);
    EXPECT_EQ(e->q, now->q);
    EXPECT_EQ(e->greedy, now->greedy);
    EXPECT_EQ(e->text, now->text);
  }
  // 2 ball bins x 25^3 memories: the first key past the last state is no state.
  auto past = l->Explain(StateKey{2 * 25 * 25 * 25});
  EXPECT_EQ(past.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(past.status().message(),
            "state key 31250 is past this state space's last state");
  EXPECT_TRUE(l->Explain(StateKey{2 * 25 * 25 * 25 - 1}).ok());
}

TEST(TdLearnerTest, SavedStateContinuesBitForBit) {
  auto a = Make(BehaviourSequenceConfig(), 5);
  ASSERT_TRUE(a->Observe(kNoBall).ok());
  for (ActionId x :
       {ActionId::kStandUp, ActionId::kSearchPinkBall, ActionId::kTurnLeft}) {
    ASSERT_TRUE(a->Command(x).ok());
    ASSERT_TRUE(a->Observe(kNoBall).ok());
  }
  ASSERT_TRUE(a->Praise().ok());
  ASSERT_TRUE(a->Observe(kBall).ok());
  ASSERT_TRUE(a->Choose().ok());
  const std::string saved = a->SaveState();  // mid-episode, action running
  auto captured = a->CaptureState();
  auto b = Make(BehaviourSequenceConfig(), 999);
  ASSERT_TRUE(b->LoadState(saved).ok());
  EXPECT_EQ(a->Fingerprint(), b->Fingerprint());
  for (int i = 0; i < 30; ++i) {
    std::span<const double> frame(i % 7 == 3 ? kNoBall : kBall, 1);
    auto ra = a->Observe(frame);
    auto rb = b->Observe(frame);
    ASSERT_TRUE(ra.ok() && rb.ok());
    EXPECT_EQ(ra->state, rb->state);
    if (!a->has_state()) continue;
    auto ca = a->Choose();
    auto cb = b->Choose();  // same RNG state, so the same choice
    ASSERT_TRUE(ca.ok() && cb.ok());
    EXPECT_EQ(ca->action, cb->action);
  }
  EXPECT_EQ(a->Fingerprint(), b->Fingerprint());
  EXPECT_TRUE(dynamic_cast<TdLearner*>(a.get())->q_table()->Equals(*b->q_table()));
  // A capture serializes the state as it was when taken, whatever came after.
  EXPECT_EQ(captured(), saved);

  // Damaged bytes are refused and leave the learner as it was.
  const uint64_t fp = b->Fingerprint();
  EXPECT_FALSE(b->LoadState(saved.substr(0, saved.size() - 5)).ok());
  EXPECT_FALSE(b->LoadState("not a state").ok());
  auto other = Make(TinyConfig(Algorithm::kWatkinsQ));
  EXPECT_EQ(other->LoadState(saved).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(b->Fingerprint(), fp);
}

// s0 -sit-> s1 -stand-> s0 -sit-> s1 by the policy, then scolding: s1 was
// passed at step 1 without the episode ending.
void WalkBackToAKnownState(Learner& l) {
  ASSERT_TRUE(l.Observe(kNoBall).ok());
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(l.Act(i % 2 == 0 ? kSit : kStand, ActionSource::kPolicy).ok());
    ASSERT_TRUE(l.Observe(i % 2 == 0 ? kBall : kNoBall).ok());
  }
}

TEST(TdLearnerTest, FeedbackAtAStatePassedEarlierIsNoFinalStateWhenSkipped) {
  for (FinalKey key : {FinalKey::kState, FinalKey::kTransition}) {
    SCOPED_TRACE(key == FinalKey::kState ? "state keys" : "transition keys");
    LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
    c.reward.final_key = key;
    c.reward.skip_revisited_finals = true;
    auto l = Make(c);
    WalkBackToAKnownState(*l);
    const float before = Q(*l, kNoBall, kSit);
    auto fb = l->Scold();
    ASSERT_TRUE(fb.ok());
    // Learnt as the last step's reward and the episode ended, but no entry.
    EXPECT_TRUE(fb->revisited);
    EXPECT_EQ(fb->reward_entry, 0u);
    EXPECT_EQ(fb->reward.kind, RewardKind::kNegativeFinal);
    EXPECT_DOUBLE_EQ(fb->reward.value, -1.0);
    EXPECT_TRUE(fb->learnt_transition);
    EXPECT_LT(Q(*l, kNoBall, kSit), before);
    EXPECT_FALSE(l->has_state());
    EXPECT_EQ(l->reward_model().num_negative(), 0u);
    // Reaching s1 again does not end the next episode.
    ASSERT_TRUE(l->Observe(kNoBall).ok());
    ASSERT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());
    auto r = l->Observe(kBall);
    ASSERT_TRUE(r.ok());
    EXPECT_FALSE(r->episode_ended);
    // Scolded on its first visit in this episode, s1 is a final state.
    auto first = l->Scold();
    ASSERT_TRUE(first.ok());
    EXPECT_FALSE(first->revisited);
    EXPECT_NE(first->reward_entry, 0u);
    EXPECT_EQ(l->reward_model().num_negative(), 1u);
  }
}

TEST(TdLearnerTest, TransitionKeysCountOnlyTheSameTransitionAsARevisit) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.reward.final_key = FinalKey::kTransition;
  c.reward.skip_revisited_finals = true;
  auto l = Make(c);
  // s0 -sit-> s1 -sit-> s1: s1 reached again, but by another transition.
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Observe(kBall).ok());
  auto fb = l->Praise();
  ASSERT_TRUE(fb.ok());
  EXPECT_FALSE(fb->revisited);
  EXPECT_EQ(l->reward_model().num_positive(), 1u);
}

TEST(TdLearnerTest, WithoutTheOptionRevisitedStatesBecomeFinalAsInTheThesis) {
  auto l = Make(TinyConfig(Algorithm::kWatkinsQ));
  WalkBackToAKnownState(*l);
  auto fb = l->Scold();
  ASSERT_TRUE(fb.ok());
  EXPECT_FALSE(fb->revisited);
  EXPECT_NE(fb->reward_entry, 0u);
  EXPECT_EQ(l->reward_model().num_negative(), 1u);
}

TEST(TdLearnerTest, TheEpisodePathSurvivesSaveAndLoad) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.reward.skip_revisited_finals = true;
  auto a = Make(c);
  WalkBackToAKnownState(*a);
  const std::string saved = a->SaveState();
  auto b = Make(c);
  ASSERT_TRUE(b->LoadState(saved).ok());
  auto fb = b->Scold();
  ASSERT_TRUE(fb.ok());
  EXPECT_TRUE(fb->revisited);
  EXPECT_EQ(b->reward_model().num_negative(), 0u);
  // A damaged path block is refused, naming it, and changes nothing.
  auto d = Make(c);
  const uint64_t fp = d->Fingerprint();
  std::string bad = saved;
  // The block ends the state: tag, step count, 4 hashes (start + 3 steps).
  bad[bad.size() - 4 * 8 - 8 - 1] = 'X';
  Status s = d->LoadState(bad);
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_NE(s.message().find("episode path"), std::string::npos) << s.message();
  EXPECT_EQ(d->Fingerprint(), fp);
  EXPECT_FALSE(d->has_state());
}

TEST(TdLearnerTest, TransitionKeyedCommandsRewardOnlyTheCommandedAction) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.reward.rc_key = FinalKey::kTransition;
  auto l = Make(c);
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Command(kSit).ok());
  auto taught = l->Observe(kBall);
  ASSERT_TRUE(taught.ok());
  EXPECT_EQ(taught->reward.kind, RewardKind::kRemoteControl);
  // The policy reaches the same state by standing up: no reward for it.
  ASSERT_TRUE(l->Act(kStand, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Act(kStand, ActionSource::kPolicy).ok());
  auto own = l->Observe(kBall);
  ASSERT_TRUE(own.ok());
  EXPECT_EQ(own->reward.kind, RewardKind::kNone);
  // The commanded step again is rewarded, as in the thesis.
  ASSERT_TRUE(l->Act(kStand, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());
  auto again = l->Observe(kBall);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->reward.kind, RewardKind::kRemoteControl);
  // rc_key cannot change on a live learner.
  RewardOptions other = c.reward;
  other.rc_key = FinalKey::kState;
  EXPECT_EQ(dynamic_cast<TdLearner*>(l.get())->SetParams(c.td, c.policy, other).code(),
            StatusCode::kFailedPrecondition);
}

TEST(TdLearnerTest, MeanFinalValuesLearnOnePraiseAsHalfAReward) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.reward.resolve_by_evidence = true;
  c.reward.final_value = FinalValue::kMean;
  c.reward.final_prior = 1.0;
  auto l = Make(c);
  // s1 --sit--> s0, praised once: the final entry is worth 1 / (1 + 1).
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  auto fb = l->Praise();
  ASSERT_TRUE(fb.ok());
  EXPECT_EQ(fb->reward.kind, RewardKind::kPositiveFinal);
  EXPECT_DOUBLE_EQ(fb->reward.value, 0.5);
  EXPECT_NEAR(Q(*l, kBall, kSit), 0.3 * 0.5, 1e-7);
  // Reaching it again ends the episode with the same half reward.
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());
  auto reached = l->Observe(kNoBall);
  ASSERT_TRUE(reached.ok());
  EXPECT_TRUE(reached->episode_ended);
  EXPECT_EQ(reached->reward.kind, RewardKind::kPositiveFinal);
  EXPECT_DOUBLE_EQ(reached->reward.value, 0.5);

  // Feedback at a revisited state is one judgement heard once, too.
  c.reward.skip_revisited_finals = true;
  auto r = Make(c);
  WalkBackToAKnownState(*r);
  auto revisited = r->Scold();
  ASSERT_TRUE(revisited.ok());
  EXPECT_TRUE(revisited->revisited);
  EXPECT_DOUBLE_EQ(revisited->reward.value, -0.5);
}

// s1 --sit--> s0 praised; then s1 --sit--> s0 again by the policy, where the
// episode ends by itself; then the next episode's first frame.
std::unique_ptr<Learner> EndItselfAtAPraisedState(const LearnerConfig& c) {
  auto l = Make(c);
  EXPECT_TRUE(l->Observe(kBall).ok());
  EXPECT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());
  EXPECT_TRUE(l->Observe(kNoBall).ok());
  EXPECT_TRUE(l->Praise().ok());
  EXPECT_EQ(l->judgeable_ending(), std::nullopt);  // ended by the person
  EXPECT_TRUE(l->Observe(kBall).ok());
  EXPECT_TRUE(l->Act(kSit, ActionSource::kPolicy).ok());
  auto reached = l->Observe(kNoBall);
  EXPECT_TRUE(reached.ok() && reached->episode_ended);
  EXPECT_EQ(l->judgeable_ending(), std::optional<uint64_t>(2));
  EXPECT_TRUE(l->Observe(kBall).ok());  // episode 3 begins
  return l;
}

TEST(TdLearnerTest, AScoldingOfAnEndingTheRobotReachedItselfIsEvidenceForItsEntry) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.reward.resolve_by_evidence = true;
  c.reward.final_value = FinalValue::kMean;
  auto l = EndItselfAtAPraisedState(c);
  const float before = Q(*l, kBall, kSit);
  const uint64_t entry = l->reward_model().List().front().id;
  auto judged = l->JudgeEnding(false);
  ASSERT_TRUE(judged.ok()) << judged.status().ToString();
  EXPECT_EQ(judged->episode, 2u);
  EXPECT_EQ(judged->reward_entry, entry);  // the same entry, one more judgement
  ASSERT_EQ(l->reward_model().List().size(), 1u);
  const RewardEntry e = l->reward_model().List().front();
  EXPECT_EQ(e.positive, 1u);
  EXPECT_EQ(e.negative, 1u);
  // One praise, one scolding: a tie, which goes to negative, worth
  // (1 - 1) / (2 + 1) = 0; the transition moves towards it without traces.
  EXPECT_EQ(judged->reward.kind, RewardKind::kNegativeFinal);
  EXPECT_DOUBLE_EQ(judged->reward.value, 0.0);
  EXPECT_NEAR(Q(*l, kBall, kSit), before + 0.3 * (0.0 - before), 1e-6);
  // The running episode is untouched, and the ending is judged once.
  EXPECT_TRUE(l->has_state());
  EXPECT_EQ(l->episode(), 3u);
  EXPECT_EQ(l->judgeable_ending(), std::nullopt);
  EXPECT_EQ(l->JudgeEnding(true).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(l->Choose().ok());
}

TEST(TdLearnerTest, AnEndingStaysOpenToJudgementUntilALaterEpisodeEnds) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  auto fresh = Make(c);
  EXPECT_EQ(fresh->JudgeEnding(true).status().code(), StatusCode::kFailedPrecondition);
  auto l = EndItselfAtAPraisedState(c);
  l->EndEpisode(Outcome::kAborted);  // episode 3 ends
  EXPECT_EQ(l->judgeable_ending(), std::nullopt);
  const uint64_t fp = l->Fingerprint();
  auto refused = l->JudgeEnding(false);
  EXPECT_EQ(refused.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(refused.status().message().find("no episode the robot ended itself"),
            std::string::npos)
      << refused.status().message();
  EXPECT_EQ(l->Fingerprint(), fp);
  // In the thesis's verdicts (no evidence counts) a scolding makes the state
  // negative: negative precedence.
  auto t = EndItselfAtAPraisedState(c);
  auto judged = t->JudgeEnding(false);
  ASSERT_TRUE(judged.ok());
  EXPECT_EQ(judged->reward.kind, RewardKind::kNegativeFinal);
  EXPECT_DOUBLE_EQ(judged->reward.value, -1.0);
}

TEST(TdLearnerTest, AnOpenEndingSurvivesSaveAndLoad) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.reward.skip_revisited_finals = true;  // a path block before the ending block
  auto a = EndItselfAtAPraisedState(c);
  auto b = Make(c);
  ASSERT_TRUE(b->LoadState(a->SaveState()).ok());
  EXPECT_EQ(b->judgeable_ending(), std::optional<uint64_t>(2));
  auto ja = a->JudgeEnding(false);
  auto jb = b->JudgeEnding(false);
  ASSERT_TRUE(ja.ok() && jb.ok());
  EXPECT_EQ(a->Fingerprint(), b->Fingerprint());
  EXPECT_EQ(a->SaveState(), b->SaveState());
  // A state saved with no ending open has no ending block.
  auto d = Make(c);
  ASSERT_TRUE(d->LoadState(a->SaveState()).ok());
  EXPECT_EQ(d->judgeable_ending(), std::nullopt);
  // A damaged ending block is refused.
  auto e = EndItselfAtAPraisedState(c);
  const std::string saved = e->SaveState();
  EXPECT_EQ(d->LoadState(saved.substr(0, saved.size() - 3)).code(),
            StatusCode::kDataLoss);
  EXPECT_EQ(d->LoadState(saved + "x").code(), StatusCode::kDataLoss);
  EXPECT_EQ(d->judgeable_ending(), std::nullopt);
}

// A distance in three bins and a voice flag, memory 1, three actions: the
// states along the distance are neighbours for fill_unvisited.
LearnerConfig FillConfig(std::vector<std::string> fill) {
  LearnerConfig c;
  c.sensors = {{"Pink_Ball_D", *Discretizer::EqualWidth(0, 3, 3), {}},
               {"AU_Voice_ID", *Discretizer::Integer(0, 1), {}}};
  c.actions = *ActionSet::Create({kSit, kStand, ActionId::kWalkForward});
  c.memory_length = 1;
  c.td.instant_replays = 0;
  c.policy.beta = 50;
  c.reward.remote_control_reward = 0.2;
  c.fill_unvisited = std::move(fill);
  return c;
}

// One taught episode from distance bin `bin` (voice 0, empty memory): the
// person commands `action` and praises the state it reaches.
void TeachAt(Learner& l, double distance, ActionId action) {
  const double at[] = {distance, 0};
  ASSERT_TRUE(l.Observe(at).ok());
  ASSERT_TRUE(l.Command(action).ok());
  const double after[] = {distance, 0};
  ASSERT_TRUE(l.Observe(after).ok());
  ASSERT_TRUE(l.Praise().ok());
}

std::vector<float> Values(Learner& l, double distance, double voice,
                          std::vector<ActionId> memory = {}) {
  const double raw[] = {distance, voice};
  auto q = l.QValues(raw, memory);
  EXPECT_TRUE(q.ok()) << q.status().ToString();
  return q.ok() ? *q : std::vector<float>{};
}

TEST(TdLearnerTest, AStateThatLearntNothingBorrowsItsNeighboursValues) {
  auto filled = Make(FillConfig({"Pink_Ball_D"}));
  auto plain = Make(FillConfig({}));
  for (Learner* l : {filled.get(), plain.get()}) TeachAt(*l, 1.5, kSit);  // bin 1
  const std::vector<float> taught = Values(*filled, 1.5, 0);
  ASSERT_GT(taught[0], 0.0f);  // sit
  EXPECT_EQ(Values(*plain, 1.5, 0), taught);
  // Bin 0 and bin 2 were never visited: they take bin 1's row, only with the option.
  EXPECT_EQ(Values(*filled, 0.5, 0), taught);
  EXPECT_EQ(Values(*filled, 2.5, 0), taught);
  EXPECT_EQ(Values(*plain, 0.5, 0), std::vector<float>(3, 0.0f));
  // Neighbours share every other bin and the memory.
  EXPECT_EQ(Values(*filled, 0.5, 1), std::vector<float>(3, 0.0f));
  EXPECT_EQ(Values(*filled, 0.5, 0, {kStand}), std::vector<float>(3, 0.0f));
  // Choosing and explaining read the borrowed values.
  const double hole[] = {0.5, 0};
  auto e = filled->Explain(hole, {});
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->greedy, kSit);
  EXPECT_FALSE(e->visited);
  EXPECT_NE(e->text.find("borrowed from its neighbours along Pink_Ball_D"),
            std::string::npos)
      << e->text;
  ASSERT_TRUE(filled->Observe(hole).ok());
  auto choice = filled->Choose();
  ASSERT_TRUE(choice.ok());
  EXPECT_EQ(choice->action, kSit);
  EXPECT_GT(choice->probabilities[0], 0.9f);
}

TEST(TdLearnerTest, AStateBetweenTwoLearntNeighboursTakesTheirMean) {
  auto l = Make(FillConfig({"Pink_Ball_D"}));
  TeachAt(*l, 0.5, kSit);
  TeachAt(*l, 2.5, kStand);
  const std::vector<float> low = Values(*l, 0.5, 0);
  const std::vector<float> high = Values(*l, 2.5, 0);
  const std::vector<float> middle = Values(*l, 1.5, 0);
  ASSERT_EQ(middle.size(), 3u);
  for (int a = 0; a < 3; ++a) EXPECT_FLOAT_EQ(middle[a], (low[a] + high[a]) / 2);
  // A learnt state keeps its own values: bin 0 is not pulled towards bin 1's.
  EXPECT_EQ(low[1], 0.0f);
  EXPECT_GT(low[0], 0.0f);
}

TEST(TdLearnerTest, TheRowALearnerCreatesInAHoleStartsFromTheBorrowedValues) {
  auto l = Make(FillConfig({"Pink_Ball_D"}));
  TeachAt(*l, 1.5, kSit);
  const std::vector<float> borrowed = Values(*l, 0.5, 0);
  const double hole[] = {0.5, 0};
  ASSERT_TRUE(l->Observe(hole).ok());
  ASSERT_TRUE(l->Command(ActionId::kWalkForward).ok());
  ASSERT_TRUE(l->Observe(hole).ok());
  const std::vector<float> learnt = Values(*l, 0.5, 0);
  // Only the action taken moved; sit and stand keep what the row started from.
  EXPECT_EQ(learnt[0], borrowed[0]);
  EXPECT_EQ(learnt[1], borrowed[1]);
  EXPECT_GT(learnt[2], borrowed[2]);
  // Bin 0 has learnt now: its values are its own row's.
  auto e = l->Explain(hole, {});
  ASSERT_TRUE(e.ok());
  EXPECT_TRUE(e->visited);
  EXPECT_EQ(e->text.find("borrowed"), std::string::npos) << e->text;
}

TEST(TdLearnerTest, FillUnvisitedIsValidatedNamingTheSensor) {
  LearnerConfig c = FillConfig({"Pink_Ball_H"});
  Status unknown = MakeLearner(c, {}).status();
  EXPECT_EQ(unknown.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.message().find("'Pink_Ball_H'"), std::string::npos)
      << unknown.message();
  c = FillConfig({"Pink_Ball_D", "Pink_Ball_D"});
  EXPECT_NE(MakeLearner(c, {}).status().message().find("twice"), std::string::npos);
  // Twenty sensors of 100 bins do not fit a 64-bit key: no neighbours to find.
  c = FillConfig({"s0"});
  c.sensors.clear();
  for (int i = 0; i < 20; ++i) {
    c.sensors.push_back(
        {"s" + std::to_string(i), *Discretizer::EqualWidth(0, 1, 100), {}});
  }
  Status hashed = MakeLearner(c, {}).status();
  EXPECT_EQ(hashed.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(hashed.message().find("64 bits"), std::string::npos) << hashed.message();
  c.fill_unvisited.clear();
  EXPECT_TRUE(MakeLearner(c, {}).ok());
}

TEST(PreferenceLearnerTest, HasNoEndingToJudge) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.kind = LearnerKind::kPreference;
  auto l = Make(c);
  EXPECT_EQ(l->judgeable_ending(), std::nullopt);
  EXPECT_EQ(l->JudgeEnding(true).status().code(), StatusCode::kFailedPrecondition);
}

TEST(TdLearnerTest, AQTableThatCannotGrowStopsTheLearnerWithResourceExhausted) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.sensors = {{"Pink_Ball", *Discretizer::Integer(0, 99), {}}};
  // Room for the 14 states of 16 slots; the table cannot grow to 24.
  auto made = MakeLearner(c, {.seed = 1, .max_table_bytes = 400});
  ASSERT_TRUE(made.ok()) << made.status().ToString();
  Learner& l = **made;
  Status failed;
  int states = 0;
  for (int s = 0; s < 100 && failed.ok(); ++s) {
    const double raw[] = {static_cast<double>(s)};
    StatusOr<StepResult> step = l.Observe(raw);
    if (!step.ok()) {
      failed = step.status();
      break;
    }
    failed = l.Command(s % 2 == 0 ? kSit : kStand);
    ++states;
  }
  ASSERT_EQ(failed.code(), StatusCode::kResourceExhausted) << failed.ToString();
  EXPECT_NE(failed.message().find("Q-table cannot grow"), std::string::npos)
      << failed.message();
  EXPECT_GT(states, 5);
  EXPECT_LE(l.q_table()->num_states(), 14u);
  // From then on every learning call is refused with the same error.
  EXPECT_EQ(l.Observe(kNoBall).status().code(), StatusCode::kResourceExhausted);
  EXPECT_EQ(l.Praise().status().code(), StatusCode::kResourceExhausted);
  EXPECT_EQ(l.Command(kSit).code(), StatusCode::kResourceExhausted);

  // The same events without the limit are learnt without error.
  auto unlimited = MakeLearner(c, {.seed = 1});
  ASSERT_TRUE(unlimited.ok());
  for (int s = 0; s <= states; ++s) {
    const double raw[] = {static_cast<double>(s)};
    ASSERT_TRUE((*unlimited)->Observe(raw).ok()) << s;
    ASSERT_TRUE((*unlimited)->Command(s % 2 == 0 ? kSit : kStand).ok()) << s;
  }
}

TEST(TdLearnerTest, ParametersAreValidatedNamingTheField) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.td.alpha = 1.5;
  auto l = MakeLearner(c, {});
  ASSERT_FALSE(l.ok());
  EXPECT_NE(l.status().message().find("td.alpha"), std::string::npos);
  c = TinyConfig(Algorithm::kWatkinsQ);
  c.policy.beta = -1;
  EXPECT_NE(MakeLearner(c, {}).status().message().find("policy.beta"), std::string::npos);
  c = TinyConfig(Algorithm::kWatkinsQ);
  c.memory_length = 11;
  EXPECT_NE(MakeLearner(c, {}).status().message().find("memory_length"),
            std::string::npos);
  // Mean final values weigh the evidence counts, so they need them.
  c = TinyConfig(Algorithm::kWatkinsQ);
  c.reward.final_value = FinalValue::kMean;
  Status mean = MakeLearner(c, {}).status();
  EXPECT_EQ(mean.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(mean.message().find("reward.resolve_by_evidence"), std::string::npos)
      << mean.message();
  c.reward.resolve_by_evidence = true;
  EXPECT_TRUE(MakeLearner(c, {}).ok());
  c.reward.final_prior = -1;
  EXPECT_NE(MakeLearner(c, {}).status().message().find("reward.final_prior"),
            std::string::npos);
}

TEST(PreferenceLearnerTest, PraiseRaisesAndScoldingLowersTheLastAction) {
  LearnerConfig c = TinyConfig(Algorithm::kWatkinsQ);
  c.kind = LearnerKind::kPreference;
  auto l = Make(c);
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Command(kSit).ok());
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Praise().ok());
  ASSERT_TRUE(l->Observe(kBall).ok());
  ASSERT_TRUE(l->Command(kStand).ok());
  ASSERT_TRUE(l->Observe(kNoBall).ok());
  ASSERT_TRUE(l->Scold().ok());
  auto q = l->QValues();
  ASSERT_TRUE(q.ok());
  EXPECT_FLOAT_EQ((*q)[0], 0.5f);
  EXPECT_FLOAT_EQ((*q)[1], -0.5f);
  // Context-free: the same values whatever the state.
  EXPECT_EQ(*l->QValues(kBall, {}), *l->QValues(kNoBall, {}));
}

}  // namespace
}  // namespace aibo::learning
