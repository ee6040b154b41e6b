// Scenario: everything one experiment run needs, read from a TOML file
// (experiments/README.md documents the format): the learner (passed to aibod
// as its [learner] table), the world (yard, ball placement, noise, busy lab),
// the wanted behaviour as rules over senses and actions with its success and
// failure conditions, the scripted person's imperfections, the protocol of
// rounds and phases, and the thesis's published numbers to compare with.
//
// Parsing refuses unknown keys, wrong types and bad rules with
// INVALID_ARGUMENT naming the file, the line and the field. Values are plain
// data; share them read-only between threads.
#ifndef AIBO_CLIENTS_TEACHER_SCENARIO_H_
#define AIBO_CLIENTS_TEACHER_SCENARIO_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "clients/teacher/condition.h"
#include "common/status.h"

namespace aibo::teacher {

// One rule of the wanted behaviour. While its `when` holds (and no rule
// listed before it holds), the person wants, in order: `sequence`, then
// `loop` repeated (`loops` passes; 0: for ever), then `hold` repeated until
// `until` holds, then `then`. A rule with a finite end is completed by its
// last action. A latching rule, once started, runs to its end unless a rule
// listed before it starts; a non-latching one is chosen afresh every step.
struct Rule {
  std::string name;
  Condition when;
  std::vector<int> sequence;
  std::vector<int> loop;
  int loops = 0;
  std::optional<Condition> until;
  int hold = -1;  // action id; -1: none
  std::vector<int> then;
  // The person says this voice id once the robot has held this many steps
  // (Mary's "Go ahead!"); -1: says nothing.
  int say = -1;
  int say_after = 0;
  bool latch = true;
  // Strict: any other action than the wanted one is a failure. Otherwise only
  // the `forbid` actions are, and the wanted one is what the person teaches.
  bool strict = true;
  std::vector<int> forbid;
  int line = 0;

  bool finite() const { return loop.empty() || loops > 0; }
};

struct Behaviour {
  std::vector<Rule> rules;
  // Success: completing a rule's pattern, and/or a condition on the senses
  // after a step (e.g. "Pink_Ball == 1").
  bool success_on_pattern = true;
  std::optional<Condition> success;
  // Failures: more than max_steps actions (idle too long), a wall hit, being
  // out of the yard for more than left_yard_steps actions in a row (0: never
  // a failure), a wrong action in a strict rule, or a condition after a step.
  int max_steps = 20;
  bool fail_on_wall = true;
  int left_yard_steps = 0;
  std::vector<Condition> fail_when;
};

struct BallPlacement {
  enum class Kind { kNone, kAt, kAhead, kRandom };
  std::string name;
  Kind kind = Kind::kNone;
  double x_mm = 0, y_mm = 0;  // kAt
  // kAhead / kRandom: distance from the robot's camera and bearing from its
  // gaze (positive left), drawn uniformly.
  double min_distance_mm = 300, max_distance_mm = 900;
  double min_angle_deg = 0, max_angle_deg = 0;
  bool hidden = false;    // kRandom: not in view at the start
  int after_actions = 0;  // placed after this many actions (0: at the start)
  double weight = 1.0;
};

struct World {
  double yard_width_mm = 1500, yard_depth_mm = 1500;
  double noise = 1.0;
  bool busy_lab = false;
  // Simulated seconds per real second; 0 ("max", the default): as fast as
  // the processes go, in lockstep with the person, who judges each step before
  // the world lets the robot finish its next action.
  double speed = 0.0;
  std::vector<BallPlacement> balls;  // the episode kinds; none: no ball
  // Said at every reset so the voice recogniser's last id is not carried
  // into the next episode; -1: nothing said.
  int quiet_voice_id = -1;
  double body_radius_mm = 110;
};

struct TeacherSettings {
  double wrong_feedback = 0.0;      // rate of reversed final feedback (thesis: ~5%)
  int feedback_delay_ms = 0;        // between the judged step and the feedback
  std::string feedback = "teleop";  // teleop | touch | voice
  int praise_voice = 20, scold_voice = 22;
  // When the robot ends an episode itself at a final entry and the person
  // disagrees, they delete that entry (endings.h); the thesis did so by hand.
  // Not in evaluation episodes, which only judge.
  bool remove_wrong_endings = false;
  // When the robot ends an episode itself at a final entry, the person judges
  // that ending at once by remote control - as JudgeEndingOf (endings.h)
  // says, reversed at `wrong_feedback` - and aibod
  // takes it as evidence for that entry (its ending_feedback_ms window). Not
  // in evaluation episodes.
  bool judge_endings = false;
};

enum class PhaseKind { kTeach, kOnline, kCombined, kDream, kEvaluate };
std::string_view PhaseKindName(PhaseKind kind);

struct DreamSettings {
  uint32_t sweeps = 0;
  std::optional<bool> rbf, model_replay, fading_memory;
  std::vector<double> rbf_width;
};

struct Phase {
  PhaseKind kind = PhaseKind::kTeach;
  int episodes = 0;
  DreamSettings dream;
};
// How errors name the phase at 0-based `index`: "protocol.phase[3] (dream)".
std::string PhaseField(size_t index, PhaseKind kind);

struct Protocol {
  int rounds = 5;
  std::vector<Phase> phases;  // the thesis's steps 1..n, in order
  // The (1-based) phase each round starts from: round_start[r], else 1 for
  // round 1 and repeat_from for the others.
  int repeat_from = 1;
  std::vector<int> round_start;
  // false skips the dream phases (a run without offline learning).
  bool dream = true;
  int StartOf(int round) const;     // round is 1-based; returns a 0-based index
  int evaluation_episodes() const;  // K: episodes of the evaluate phase
};

struct ThesisResults {
  std::vector<double> ours;      // successes per round, as published
  std::vector<double> explorer;  // AIBO Explorer's, where published
  int out_of = 5;
};

struct Scenario {
  std::string origin;  // the file (or text) it was read from, for errors
  std::string name;    // results are written as <name>.csv etc.
  std::string title;
  std::string learner_kind;  // td | baseline
  std::string learner_toml;  // "[learner]\n..." for aibod's config
  std::vector<int> actions;  // enabled action ids
  World world;
  Behaviour behaviour;
  TeacherSettings teacher;
  Protocol protocol;
  ThesisResults thesis;
};

// One scenario value set from the command line: "dotted.key=value" with a
// TOML value (a bare word is taken as a string), e.g. "protocol.rounds=2",
// "learner.kind=baseline". A numeric part after an array of tables picks its
// element, counting from 0 ("protocol.phase.2.rbf=false").
struct Override {
  Override(std::string kv, std::string given = "")
      : key_value(std::move(kv)), flag(std::move(given)) {}
  Override(const char* kv) : key_value(kv) {}
  std::string key_value;
  // The flag that stood for it ("--feedback-delay -5"); empty: --set.
  std::string flag;
  // How it was given, for errors: `flag`, or "--set <key_value>".
  std::string given_as() const;
};

// `overrides` are applied in order before validation. `origin` names the
// text in errors; an error in an overridden field names the override instead
// of a line ("x.toml: --wrong-feedback 2: teacher.wrong_feedback: must be in
// 0..1").
StatusOr<Scenario> ParseScenario(std::string_view text, std::string_view origin,
                                 const std::vector<Override>& overrides = {});
// NOT_FOUND when the file cannot be read; otherwise as ParseScenario.
StatusOr<Scenario> LoadScenario(const std::string& path,
                                const std::vector<Override>& overrides = {});

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_SCENARIO_H_
