// The thesis's behaviour-sequence task (section 5.3), end to end, in-process, on a
// small tabular world: the only sensor is "pink ball seen"; all 24 actions;
// memory 3; softmax beta 50.
//  - no ball:   Stand, Search, Turn left, Turn left, Turn left  -> praise
//  - ball seen: Walk backward, Turn right, Walk backward, Turn right, Sing -> praise
//  - the ball appears after Stand, Search: the second pattern from there.
// Five taught examples (remote control + praise), then ten autonomous episodes
// with only final feedback (praise on completion, scolding on a wrong action);
// then the greedy policy must perform every pattern exactly from its start state.
#include <gtest/gtest.h>

#include <vector>

#include "server/learning/learner_config.h"
#include "server/learning/policy.h"
#include "server/learning/thesis_settings.h"

namespace aibo::learning {
namespace {

using A = ActionId;
const std::vector<A> kNoBallPattern = {A::kStandUp, A::kSearchPinkBall, A::kTurnLeft,
                                       A::kTurnLeft, A::kTurnLeft};
const std::vector<A> kBallPattern = {A::kWalkBackward, A::kTurnRight, A::kWalkBackward,
                                     A::kTurnRight, A::kSingHappySong};

// One kind of episode: the ball is seen from step `ball_from` on (or never), and
// the wanted actions in order.
struct Episode {
  int ball_from;
  std::vector<A> wanted;
};

std::vector<Episode> Episodes() {
  std::vector<A> mixed = {A::kStandUp, A::kSearchPinkBall};
  mixed.insert(mixed.end(), kBallPattern.begin(), kBallPattern.end());
  return {{1 << 30, kNoBallPattern}, {0, kBallPattern}, {2, mixed}};
}

double BallAt(const Episode& e, int step) { return step >= e.ball_from ? 1.0 : 0.0; }

// Teaching: the person commands every action and praises at the end.
void Teach(Learner& l, const Episode& e) {
  double frame[1] = {BallAt(e, 0)};
  ASSERT_TRUE(l.Observe(frame).ok());
  for (size_t i = 0; i < e.wanted.size(); ++i) {
    ASSERT_TRUE(l.Command(e.wanted[i]).ok());
    frame[0] = BallAt(e, static_cast<int>(i) + 1);
    auto r = l.Observe(frame);
    ASSERT_TRUE(r.ok());
    if (r->episode_ended) return;
  }
  ASSERT_TRUE(l.Praise().ok());
}

// Autonomous: the robot chooses; the person only praises or scolds. Returns
// whether the robot did the whole pattern.
bool Autonomous(Learner& l, const Episode& e) {
  double frame[1] = {BallAt(e, 0)};
  EXPECT_TRUE(l.Observe(frame).ok());
  for (size_t i = 0; i < e.wanted.size(); ++i) {
    auto c = l.Choose();
    EXPECT_TRUE(c.ok());
    frame[0] = BallAt(e, static_cast<int>(i) + 1);
    auto r = l.Observe(frame);
    EXPECT_TRUE(r.ok());
    const bool right = c->action == e.wanted[i];
    if (r->episode_ended) return right && r->outcome == Outcome::kSuccess;
    if (!right) {
      EXPECT_TRUE(l.Scold().ok());
      return false;
    }
  }
  EXPECT_TRUE(l.Praise().ok());
  return true;
}

// Whether the greedy policy does the whole pattern, read without acting.
bool GreedyPerforms(Learner& l, const Episode& e) {
  std::vector<A> memory;  // newest first
  for (size_t i = 0; i < e.wanted.size(); ++i) {
    const double frame[1] = {BallAt(e, static_cast<int>(i))};
    const int keep = std::min<int>(3, static_cast<int>(memory.size()));
    auto q = l.QValues(frame, std::span<const A>(memory.data(), keep));
    if (!q.ok()) return false;
    const int want = l.actions().IndexOf(e.wanted[i]);
    for (int a = 0; a < static_cast<int>(q->size()); ++a) {
      if (a != want && (*q)[a] >= (*q)[want])
        return false;  // must be the one best action
    }
    memory.insert(memory.begin(), e.wanted[i]);
  }
  return true;
}

struct Result {
  bool all_patterns = false;
  int autonomous_successes = 0;
};

Result RunProtocol(LearnerKind kind, uint64_t seed) {
  LearnerConfig config = BehaviourSequenceConfig();
  config.kind = kind;
  auto made = MakeLearner(config, {.seed = seed});
  EXPECT_TRUE(made.ok());
  Learner& l = **made;
  const auto episodes = Episodes();
  for (int i = 0; i < 5; ++i) Teach(l, episodes[i % episodes.size()]);
  Result result;
  for (int i = 0; i < 10; ++i) {
    result.autonomous_successes += Autonomous(l, episodes[i % episodes.size()]);
  }
  result.all_patterns = true;
  for (const Episode& e : episodes) result.all_patterns &= GreedyPerforms(l, e);
  return result;
}

TEST(BehaviourSequenceTest, LearnsBothPatternsAcrossTwentySeeds) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Result r = RunProtocol(LearnerKind::kTd, seed);
    EXPECT_TRUE(r.all_patterns) << "seed " << seed;
    EXPECT_GE(r.autonomous_successes, 8) << "seed " << seed;
  }
}

TEST(BehaviourSequenceTest, ThePreferenceBaselineCannotLearnIt) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Result r = RunProtocol(LearnerKind::kPreference, seed);
    EXPECT_FALSE(r.all_patterns) << "seed " << seed;
  }
}

}  // namespace
}  // namespace aibo::learning
