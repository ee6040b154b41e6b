#include "clients/teacher/judge.h"

#include <gtest/gtest.h>

#include <vector>

#include "learning/actions.h"

namespace aibo::teacher {
namespace {

int A(const char* name) { return static_cast<int>(*learning::ActionFromName(name)); }

Condition C(const char* text) { return *Condition::Parse(text); }

// The behaviour-sequence test's two patterns.
Behaviour Sequences() {
  Behaviour b;
  b.max_steps = 12;
  Rule ball;
  ball.name = "ball seen";
  ball.when = C("Pink_Ball == 1");
  ball.sequence = {A("walk_backward"), A("turn_right"), A("walk_backward"),
                   A("turn_right"), A("sing_happy_song")};
  Rule none;
  none.name = "no ball";
  none.when = C("Pink_Ball == 0");
  none.sequence = {A("stand_up")};
  none.loop = {A("search_pink_ball"), A("turn_left"), A("turn_left"), A("turn_left")};
  none.loops = 1;
  b.rules = {ball, none};
  return b;
}

const Senses kNoBall = {{"Pink_Ball", 0}};
const Senses kBall = {{"Pink_Ball", 1}};
const WorldFacts kFine;

TEST(JudgeTest, CompletedPatternIsASuccess) {
  const Behaviour b = Sequences();
  Judge j(&b);
  j.StartEpisode();
  const char* want[] = {"stand_up", "search_pink_ball", "turn_left", "turn_left",
                        "turn_left"};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(j.Wanted(kNoBall), A(want[i]));
    const Verdict v = j.Step(kNoBall, A(want[i]), kNoBall, kFine);
    if (i < 4) {
      EXPECT_EQ(v.kind, Verdict::Kind::kContinue) << v.reason;
    } else {
      EXPECT_EQ(v.kind, Verdict::Kind::kSuccess);
      EXPECT_NE(v.reason.find("no ball"), std::string::npos);
    }
  }
}

TEST(JudgeTest, TheBallPreemptsAndTheSecondPatternLatches) {
  const Behaviour b = Sequences();
  Judge j(&b);
  j.StartEpisode();
  EXPECT_EQ(j.Step(kNoBall, A("stand_up"), kNoBall, kFine).kind,
            Verdict::Kind::kContinue);
  EXPECT_EQ(j.Step(kNoBall, A("search_pink_ball"), kBall, kFine).kind,
            Verdict::Kind::kContinue);
  // The ball is seen: the second pattern from its start, even when the ball
  // drops out of view while it runs.
  EXPECT_EQ(j.Wanted(kBall), A("walk_backward"));
  EXPECT_EQ(j.Step(kBall, A("walk_backward"), kBall, kFine).kind,
            Verdict::Kind::kContinue);
  EXPECT_EQ(j.Step(kBall, A("turn_right"), kNoBall, kFine).kind,
            Verdict::Kind::kContinue);
  EXPECT_EQ(j.rule(), "ball seen");
  EXPECT_EQ(j.Wanted(kNoBall), A("walk_backward"));
  EXPECT_EQ(j.Step(kNoBall, A("walk_backward"), kNoBall, kFine).kind,
            Verdict::Kind::kContinue);
  EXPECT_EQ(j.Step(kNoBall, A("turn_right"), kNoBall, kFine).kind,
            Verdict::Kind::kContinue);
  EXPECT_EQ(j.Step(kNoBall, A("sing_happy_song"), kNoBall, kFine).kind,
            Verdict::Kind::kSuccess);
}

TEST(JudgeTest, AWrongActionInASequenceFails) {
  const Behaviour b = Sequences();
  Judge j(&b);
  j.StartEpisode();
  EXPECT_EQ(j.Step(kBall, A("walk_backward"), kBall, kFine).kind,
            Verdict::Kind::kContinue);
  const Verdict v = j.Step(kBall, A("turn_left"), kBall, kFine);
  EXPECT_EQ(v.kind, Verdict::Kind::kFailure);
  EXPECT_NE(v.reason.find("turn_left where 'ball seen' wants turn_right"),
            std::string::npos)
      << v.reason;
}

TEST(JudgeTest, ToleratedMistakesNeitherFailNorAdvance) {
  const Behaviour b = Sequences();
  Judge j(&b);
  j.StartEpisode();
  EXPECT_EQ(j.Step(kBall, A("lie_down"), kBall, kFine, true).kind,
            Verdict::Kind::kContinue);
  EXPECT_EQ(j.Wanted(kBall), A("walk_backward"));
}

TEST(JudgeTest, GroundTruthFailures) {
  Behaviour b = Sequences();
  b.left_yard_steps = 2;
  Judge j(&b);
  j.StartEpisode();
  WorldFacts wall;
  wall.wall_hit = true;
  Verdict v = j.Step(kNoBall, A("stand_up"), kNoBall, wall);
  EXPECT_EQ(v.kind, Verdict::Kind::kFailure);
  EXPECT_NE(v.reason.find("wall"), std::string::npos);

  j.StartEpisode();
  WorldFacts out;
  out.in_yard = false;
  EXPECT_EQ(j.Step(kNoBall, A("stand_up"), kNoBall, out).kind, Verdict::Kind::kContinue);
  EXPECT_EQ(j.Step(kNoBall, A("search_pink_ball"), kNoBall, out).kind,
            Verdict::Kind::kContinue);
  v = j.Step(kNoBall, A("turn_left"), kNoBall, out);
  EXPECT_EQ(v.kind, Verdict::Kind::kFailure);
  EXPECT_NE(v.reason.find("out of the yard"), std::string::npos);
}

// The learning test's shape: any way to the ball will do; too long fails.
TEST(JudgeTest, LenientRulesSucceedOnAConditionAndFailWhenTooLong) {
  Behaviour b;
  b.success_on_pattern = false;
  b.success = C("Pink_Ball == 1");
  b.max_steps = 3;
  Rule look;
  look.name = "look around";
  look.when = C("Pink_Ball == 0");
  look.loop = {A("turn_left")};
  look.latch = false;
  look.strict = false;
  look.forbid = {A("lie_down")};
  b.rules = {look};
  Judge j(&b);
  j.StartEpisode();
  EXPECT_EQ(j.Wanted(kNoBall), A("turn_left"));
  EXPECT_EQ(j.Step(kNoBall, A("walk_forward"), kNoBall, kFine).kind,
            Verdict::Kind::kContinue);
  EXPECT_EQ(j.Step(kNoBall, A("turn_right"), kBall, kFine).kind, Verdict::Kind::kSuccess);

  j.StartEpisode();
  EXPECT_EQ(j.Step(kNoBall, A("lie_down"), kNoBall, kFine).kind, Verdict::Kind::kFailure);

  j.StartEpisode();
  EXPECT_EQ(j.Step(kNoBall, A("turn_left"), kNoBall, kFine).kind,
            Verdict::Kind::kContinue);
  EXPECT_EQ(j.Step(kNoBall, A("turn_left"), kNoBall, kFine).kind,
            Verdict::Kind::kContinue);
  const Verdict v = j.Step(kNoBall, A("turn_left"), kNoBall, kFine);
  EXPECT_EQ(v.kind, Verdict::Kind::kFailure);
  EXPECT_NE(v.reason.find("not done after 3"), std::string::npos);
}

// Andy's test: sit, keep sitting until "Go ahead!", then sing.
TEST(JudgeTest, HoldUntilTheVoiceThenSing) {
  Behaviour b;
  Rule near;
  near.name = "ball near";
  near.when = C("Pink_Ball == 1");
  near.sequence = {A("sit_down")};
  near.hold = A("sit_down");
  near.until = C("AU_Voice_ID == 37");
  near.then = {A("sing_happy_song")};
  near.say = 37;
  near.say_after = 2;
  b.rules = {near};
  Judge j(&b);
  const Senses ball = {{"Pink_Ball", 1}, {"AU_Voice_ID", 0}};
  const Senses heard = {{"Pink_Ball", 0}, {"AU_Voice_ID", 37}};
  const Senses quiet = {{"Pink_Ball", 0}, {"AU_Voice_ID", 0}};

  j.StartEpisode();
  EXPECT_EQ(j.Step(ball, A("sit_down"), quiet, kFine).kind, Verdict::Kind::kContinue);
  EXPECT_EQ(j.TakeSay(), -1);
  EXPECT_EQ(j.Step(quiet, A("sit_down"), quiet, kFine).kind, Verdict::Kind::kContinue);
  EXPECT_EQ(j.TakeSay(), -1);
  EXPECT_EQ(j.Step(quiet, A("sit_down"), quiet, kFine).kind, Verdict::Kind::kContinue);
  EXPECT_EQ(j.TakeSay(), 37);
  EXPECT_EQ(j.TakeSay(), -1);  // once
  EXPECT_EQ(j.Wanted(heard), A("sing_happy_song"));
  EXPECT_EQ(j.Step(heard, A("sing_happy_song"), heard, kFine).kind,
            Verdict::Kind::kSuccess);

  // Singing before the command is wrong.
  j.StartEpisode();
  EXPECT_EQ(j.Step(ball, A("sit_down"), quiet, kFine).kind, Verdict::Kind::kContinue);
  const Verdict early = j.Step(quiet, A("sing_happy_song"), quiet, kFine);
  EXPECT_EQ(early.kind, Verdict::Kind::kFailure);
  EXPECT_NE(early.reason.find("wants sit_down"), std::string::npos);
}

}  // namespace
}  // namespace aibo::teacher
