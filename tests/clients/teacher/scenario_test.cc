#include "clients/teacher/scenario.h"

#include <gtest/gtest.h>

#include <string>

#include "learning/actions.h"

namespace aibo::teacher {
namespace {

int A(const char* name) { return static_cast<int>(*learning::ActionFromName(name)); }

// A small valid scenario; tests break one thing at a time.
const char* kValid = R"(name = "small"
title = "A small test"

[learner]
kind = "td"
memory_length = 2
actions = ["stand_up", "turn_left", "sit_down", "do_nothing"]

[[learner.sensors]]
name = "Pink_Ball"
kind = "integer"
min = 0
max = 1

[world]
yard_width_mm = 3000

[[world.ball]]
name = "none"
place = "none"

[behaviour]
max_steps = 6

[[behaviour.rule]]
name = "greet"
when = "Pink_Ball == 0"
do = ["stand_up", "turn_left", "sit_down"]

[protocol]
rounds = 3
repeat_from = 2

[[protocol.phase]]
kind = "teach"
episodes = 2

[[protocol.phase]]
kind = "evaluate"
episodes = 3
)";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(ScenarioTest, ParsesAValidScenario) {
  auto s = ParseScenario(kValid, "small.toml");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->name, "small");
  EXPECT_EQ(s->learner_kind, "td");
  EXPECT_EQ(s->actions.size(), 4u);
  ASSERT_EQ(s->behaviour.rules.size(), 1u);
  EXPECT_EQ(s->behaviour.rules[0].sequence,
            (std::vector<int>{A("stand_up"), A("turn_left"), A("sit_down")}));
  EXPECT_EQ(s->world.yard_width_mm, 3000);
  EXPECT_EQ(s->protocol.evaluation_episodes(), 3);
  EXPECT_EQ(s->protocol.StartOf(1), 0);
  EXPECT_EQ(s->protocol.StartOf(2), 1);
  EXPECT_NE(s->learner_toml.find("[learner]"), std::string::npos);
  EXPECT_NE(s->learner_toml.find("Pink_Ball"), std::string::npos);
}

TEST(ScenarioTest, UnknownKeyNamesTheFieldAndLine) {
  auto s = ParseScenario(Replace(kValid, "max_steps = 6", "max_step = 6"), "small.toml");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("small.toml:23: behaviour.max_step: unknown key"),
            std::string::npos)
      << s.status().message();
  auto learner =
      ParseScenario(Replace(kValid, "memory_length = 2", "memory = 2"), "x.toml");
  ASSERT_FALSE(learner.ok());
  EXPECT_NE(learner.status().message().find("learner.memory: unknown key"),
            std::string::npos)
      << learner.status().message();
  auto sensor = ParseScenario(Replace(kValid, "min = 0", "minimum = 0"), "x.toml");
  ASSERT_FALSE(sensor.ok());
  EXPECT_NE(sensor.status().message().find("learner.sensors[0].minimum"),
            std::string::npos)
      << sensor.status().message();
}

TEST(ScenarioTest, BadRulesAreRefusedNamingTheRule) {
  auto action = ParseScenario(
      Replace(kValid, "\"sit_down\"]\n\n[protocol]", "\"sit_dwn\"]\n\n[protocol]"),
      "x.toml");
  ASSERT_FALSE(action.ok());
  EXPECT_NE(
      action.status().message().find("behaviour.rule[0].do: unknown action 'sit_dwn'"),
      std::string::npos)
      << action.status().message();
  auto when = ParseScenario(
      Replace(kValid, "when = \"Pink_Ball == 0\"", "when = \"Pink == 0\""), "x.toml");
  ASSERT_FALSE(when.ok());
  EXPECT_NE(when.status().message().find("behaviour.rule[0].when"), std::string::npos);
  EXPECT_NE(when.status().message().find("unknown variable 'Pink'"), std::string::npos);
  auto disabled =
      ParseScenario(Replace(kValid, "do = [\"stand_up\", \"turn_left\", \"sit_down\"]",
                            "do = [\"lie_down\"]"),
                    "x.toml");
  ASSERT_FALSE(disabled.ok());
  EXPECT_NE(disabled.status().message().find("'lie_down' is not in learner.actions"),
            std::string::npos)
      << disabled.status().message();
  auto hold = ParseScenario(Replace(kValid, "do = [\"stand_up\",",
                                    "until = \"AU_Voice_ID == 37\"\ndo = [\"stand_up\","),
                            "x.toml");
  ASSERT_FALSE(hold.ok());
  EXPECT_NE(hold.status().message().find("until and hold go together"), std::string::npos)
      << hold.status().message();
}

TEST(ScenarioTest, MissingSectionsAndBadValuesAreNamed) {
  const std::string text = kValid;
  auto no_protocol = ParseScenario(text.substr(0, text.find("[protocol]")), "x.toml");
  ASSERT_FALSE(no_protocol.ok());
  EXPECT_NE(no_protocol.status().message().find("protocol: required section [protocol]"),
            std::string::npos)
      << no_protocol.status().message();
  auto no_eval = ParseScenario(
      Replace(kValid, "kind = \"evaluate\"", "kind = \"online\""), "x.toml");
  ASSERT_FALSE(no_eval.ok());
  EXPECT_NE(no_eval.status().message().find("exactly one evaluate phase"),
            std::string::npos);
  auto phase =
      ParseScenario(Replace(kValid, "kind = \"teach\"", "kind = \"teching\""), "x.toml");
  ASSERT_FALSE(phase.ok());
  EXPECT_NE(
      phase.status().message().find("protocol.phase[0].kind: unknown phase 'teching'"),
      std::string::npos)
      << phase.status().message();
  auto type =
      ParseScenario(Replace(kValid, "rounds = 3", "rounds = \"three\""), "x.toml");
  ASSERT_FALSE(type.ok());
  EXPECT_NE(type.status().message().find("protocol.rounds: expected an integer"),
            std::string::npos);
  auto syntax = ParseScenario(Replace(kValid, "rounds = 3", "rounds = = 3"), "x.toml");
  ASSERT_FALSE(syntax.ok());
  EXPECT_NE(syntax.status().message().find("x.toml:"), std::string::npos);
}

TEST(ScenarioTest, OverridesApplyBeforeValidation) {
  auto s = ParseScenario(
      kValid, "x.toml",
      {"protocol.rounds=2", "learner.kind=baseline", "teacher.wrong_feedback=0.1"});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->protocol.rounds, 2);
  EXPECT_EQ(s->learner_kind, "baseline");
  EXPECT_DOUBLE_EQ(s->teacher.wrong_feedback, 0.1);
  EXPECT_NE(s->learner_toml.find("baseline"), std::string::npos);
  auto bad = ParseScenario(kValid, "x.toml", {"teacher.wrong_feedback=2"});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("teacher.wrong_feedback: must be in 0..1"),
            std::string::npos);
  EXPECT_FALSE(ParseScenario(kValid, "x.toml", {"no-equals-sign"}).ok());
}

// An error in a value the command line set names how it was given, not a
// line of the file: the flag that stands for it, or the --set.
TEST(ScenarioTest, AnOverriddenValueThatIsWrongNamesItsFlag) {
  struct Case {
    Override given;
    std::string message;
  };
  for (const Case& c : {
           Case{Override("teacher.feedback_delay_ms=-5", "--feedback-delay -5"),
                "x.toml: --feedback-delay -5: teacher.feedback_delay_ms: must be >= 0"},
           Case{"teacher.wrong_feedback=2",
                "x.toml: --set teacher.wrong_feedback=2: teacher.wrong_feedback: must "
                "be in 0..1"},
           Case{"protocol.phase.0.episodes=0",
                "--set protocol.phase.0.episodes=0: protocol.phase[0].episodes"},
           Case{Override("teacher.feedback_delay_ms=300", "--feedback-delay 300"),
                "--feedback-delay 300: teacher.feedback_delay_ms: a delay needs a "
                "finite world.speed"},
           Case{Override("teacher.feedback_delay_ms=300", "--feedback-delay 300"),
                "e.g. --set world.speed=25"},
       }) {
    auto s = ParseScenario(kValid, "x.toml", {c.given});
    ASSERT_FALSE(s.ok()) << c.message;
    EXPECT_NE(s.status().message().find(c.message), std::string::npos)
        << s.status().message();
  }
}

TEST(ScenarioTest, ADreamPhaseTakesItsOptions) {
  const std::string dream = std::string(kValid) +
                            "\n[[protocol.phase]]\nkind = \"dream\"\nsweeps = 7\n"
                            "rbf = true\nrbf_width = [0.5]\n";
  auto s = ParseScenario(dream, "x.toml");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->protocol.phases.size(), 3u);
  EXPECT_EQ(s->protocol.phases[2].dream.sweeps, 7u);
  EXPECT_EQ(s->protocol.phases[2].dream.rbf, std::optional<bool>(true));
  EXPECT_EQ(s->protocol.phases[2].dream.rbf_width, std::vector<double>{0.5});
  EXPECT_EQ(PhaseField(2, PhaseKind::kDream), "protocol.phase[2] (dream)");
  EXPECT_EQ(s->origin, "x.toml");
  auto negative = ParseScenario(dream, "x.toml", {"protocol.phase.2.sweeps=-1"});
  ASSERT_FALSE(negative.ok());
  EXPECT_NE(negative.status().message().find("protocol.phase[2].sweeps: must be in "
                                             "0..100000000"),
            std::string::npos)
      << negative.status().message();
}

TEST(ScenarioTest, TheTeacherMayRemoveWrongEndings) {
  auto plain = ParseScenario(kValid, "x.toml");
  ASSERT_TRUE(plain.ok()) << plain.status().ToString();
  EXPECT_FALSE(plain->teacher.remove_wrong_endings);
  auto on = ParseScenario(kValid, "x.toml", {"teacher.remove_wrong_endings=true"});
  ASSERT_TRUE(on.ok()) << on.status().ToString();
  EXPECT_TRUE(on->teacher.remove_wrong_endings);
  auto bad = ParseScenario(kValid, "x.toml", {"teacher.remove_wrong_endings=\"yes\""});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("teacher.remove_wrong_endings: expected true or false"),
            std::string::npos)
      << bad.status().message();
}

// At "max" the world waits for each judgement (lockstep), so a feedback delay
// could not make praise late: such a scenario is refused, naming the field.
TEST(ScenarioTest, AFeedbackDelayNeedsAFiniteSpeed) {
  auto max = ParseScenario(kValid, "x.toml", {"world.speed=\"max\""});
  ASSERT_TRUE(max.ok()) << max.status().ToString();
  EXPECT_EQ(max->world.speed, 0.0);
  auto delayed = ParseScenario(kValid, "x.toml",
                               {"world.speed=10", "teacher.feedback_delay_ms=300"});
  ASSERT_TRUE(delayed.ok()) << delayed.status().ToString();
  // "max" is the default.
  EXPECT_FALSE(ParseScenario(kValid, "x.toml", {"teacher.feedback_delay_ms=300"}).ok());
  auto both = ParseScenario(kValid, "x.toml",
                            {"world.speed=\"max\"", "teacher.feedback_delay_ms=300"});
  ASSERT_FALSE(both.ok());
  EXPECT_EQ(both.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(both.status().message().find(
                "teacher.feedback_delay_ms: a delay needs a finite world.speed"),
            std::string::npos)
      << both.status().message();
  EXPECT_TRUE(ParseScenario(kValid, "x.toml",
                            {"world.speed=\"max\"", "teacher.feedback_delay_ms=0"})
                  .ok());
}

TEST(ScenarioTest, AibodIsToldThatAPromptPersonHasNoDelayToCredit) {
  const std::string none = "feedback_delay_ms = [ 0, 0 ]";
  auto prompt = ParseScenario(kValid, "x.toml");
  ASSERT_TRUE(prompt.ok()) << prompt.status().ToString();
  EXPECT_NE(prompt->learner_toml.find(none), std::string::npos) << prompt->learner_toml;
  // A late person is the one the recommended profile's default describes.
  auto late = ParseScenario(kValid, "x.toml",
                            {"world.speed=10", "teacher.feedback_delay_ms=300"});
  ASSERT_TRUE(late.ok());
  EXPECT_EQ(late->learner_toml.find("feedback_delay_ms"), std::string::npos)
      << late->learner_toml;
  // The scenario's own word, and the other profiles, stand.
  auto own = ParseScenario(kValid, "x.toml", {"learner.feedback_delay_ms=[500, 900]"});
  ASSERT_TRUE(own.ok()) << own.status().ToString();
  EXPECT_NE(own->learner_toml.find("feedback_delay_ms = [ 500, 900 ]"), std::string::npos)
      << own->learner_toml;
  auto custom = ParseScenario(kValid, "x.toml", {"learner.profile=\"custom\""});
  ASSERT_TRUE(custom.ok());
  EXPECT_EQ(custom->learner_toml.find("feedback_delay_ms"), std::string::npos);
}

TEST(ScenarioTest, TheTeacherMayJudgeEndings) {
  auto plain = ParseScenario(kValid, "x.toml");
  ASSERT_TRUE(plain.ok()) << plain.status().ToString();
  EXPECT_FALSE(plain->teacher.judge_endings);
  auto on = ParseScenario(kValid, "x.toml", {"teacher.judge_endings=true"});
  ASSERT_TRUE(on.ok()) << on.status().ToString();
  EXPECT_TRUE(on->teacher.judge_endings);
  auto bad = ParseScenario(kValid, "x.toml", {"teacher.judge_endings=1"});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("teacher.judge_endings"), std::string::npos)
      << bad.status().message();
}

TEST(ScenarioTest, OverridesReachIntoArraysOfTablesByIndex) {
  auto s = ParseScenario(kValid, "x.toml",
                         {"protocol.phase.1.episodes=4", "world.ball.0.name=\"empty\""});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->protocol.phases.size(), 2u);
  EXPECT_EQ(s->protocol.phases[0].episodes, 2);
  EXPECT_EQ(s->protocol.phases[1].episodes, 4);
  ASSERT_EQ(s->world.balls.size(), 1u);
  EXPECT_EQ(s->world.balls[0].name, "empty");
  for (const char* bad : {"protocol.phase.2.episodes=4", "protocol.phase.x.episodes=4",
                          "protocol.phase.1=4"}) {
    auto r = ParseScenario(kValid, "x.toml", {bad});
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.status().message().find("'phase' has 2 tables"), std::string::npos)
        << r.status().message();
  }
}

TEST(ScenarioTest, TheShippedExperimentsParse) {
  for (const char* name :
       {"learning_test", "behaviour_sequence", "andys_test", "andys_test_improved"}) {
    const std::string path =
        std::string(AIBO_SOURCE_DIR) + "/experiments/" + name + ".toml";
    auto s = LoadScenario(path);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    EXPECT_EQ(s->name, name);
    EXPECT_EQ(s->protocol.evaluation_episodes(), 5);
    EXPECT_FALSE(s->thesis.ours.empty());
    auto baseline = LoadScenario(path, {"learner.kind=baseline"});
    ASSERT_TRUE(baseline.ok()) << baseline.status().ToString();
  }
  EXPECT_EQ(LoadScenario("no/such/file.toml").status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace aibo::teacher
