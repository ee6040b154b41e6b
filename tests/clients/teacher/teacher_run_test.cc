// End to end: aibo-teacher runs a small scenario with two seeds through the
// real aibo-sim, rcode-bridge and aibod, and writes the CSV, the Markdown
// table and the plot; the robot must have learnt (last round above the first).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "clients/teacher/report.h"
#include "common/child_process.h"

namespace aibo::teacher {
namespace {

// Runs aibo-teacher; its standard error goes to `stderr_path` and its
// standard output to `stdout_path` when given. -1 when it could not start or
// a signal ended it.
int RunTeacher(std::vector<std::string> args, const std::string& stderr_path = "",
               const std::string& stdout_path = "") {
  ChildOptions o;
  o.args = std::move(args);
  if (!stderr_path.empty()) {
    std::filesystem::remove(stderr_path);  // stderr is appended to it
    o.stderr_path = stderr_path;
  }
  if (!stdout_path.empty()) {
    std::filesystem::remove(stdout_path);
    o.stdout_to = ChildOptions::Stdout::kFile;
    o.stdout_path = stdout_path;
  }
  StatusOr<std::unique_ptr<ChildProcess>> teacher =
      ChildProcess::Start(AIBO_TEACHER_BIN, std::move(o));
  if (!teacher.ok()) return -1;
  const int code = (*teacher)->Wait();
  return code < 0 ? -1 : code;
}

// A fresh directory for a run's results; "" when none could be made.
std::string MakeTempDir() {
  char dir[] = "/tmp/teacher-run-XXXXXX";
  return mkdtemp(dir) != nullptr ? std::string(dir) : std::string();
}

std::string SmallScenario() {
  return std::string(AIBO_SOURCE_DIR) + "/tests/clients/teacher/small_sequence.toml";
}

// The directory a --keep-logs run names on standard error ("... kept in DIR").
std::string KeptDir(const std::string& err) {
  const std::string mark = "kept in ";
  const size_t at = err.find(mark);
  if (at == std::string::npos) return "";
  const size_t end = err.find('\n', at);
  return err.substr(at + mark.size(), end - at - mark.size());
}

// Runs aibo-teacher with `args`, expecting it to exit with `code` and say
// `message` on standard error (written to `err_path`).
void ExpectRefusal(const std::vector<std::string>& args, const std::string& err_path,
                   int code, const std::string& message) {
  EXPECT_EQ(RunTeacher(args, err_path), code) << message;
  auto err = ReadFile(err_path);
  ASSERT_TRUE(err.ok());
  EXPECT_NE(err->find(message), std::string::npos) << *err;
}

TEST(TeacherRunTest, SmallScenarioLearnsAndWritesTableAndPlot) {
  const std::string out = MakeTempDir();
  ASSERT_FALSE(out.empty());
  const std::string scenario = SmallScenario();
  ASSERT_EQ(RunTeacher({"run", scenario, "--seeds", "2", "--jobs", "1", "--out", out,
                        "--no-progress"}),
            0);
  for (const char* ext : {".csv", ".md", ".svg", ".png"}) {
    EXPECT_TRUE(std::filesystem::exists(out + "/small_sequence" + ext)) << ext;
  }
  auto csv = ReadFile(out + "/small_sequence.csv");
  ASSERT_TRUE(csv.ok());
  auto rows = ParseCsv(*csv, "small_sequence.csv");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 6u);  // 2 seeds x 3 rounds
  const auto summary = Summarize(*rows);
  ASSERT_EQ(summary.size(), 3u);
  EXPECT_EQ(summary.front().trials, 8);
  EXPECT_GT(summary.back().rate, summary.front().rate)
      << "first round " << summary.front().successes << "/" << summary.front().trials
      << ", last " << summary.back().successes << "/" << summary.back().trials;
  int commands = 0, shown = 0, shown_ok = 0;
  for (const RoundRow& r : *rows) {
    commands += r.teaching_commands;
    shown += r.demonstrations;
    shown_ok += r.demonstrations_succeeded;
  }
  EXPECT_GT(commands, 0);
  EXPECT_EQ(shown, 8);  // 2 seeds x rounds 2 and 3 x 2 taught episodes
  EXPECT_EQ(shown_ok, 8) << "the person's own pattern always completes";
  auto md = ReadFile(out + "/small_sequence.md");
  ASSERT_TRUE(md.ok());
  EXPECT_NE(md->find("| 3 |"), std::string::npos) << *md;
  EXPECT_NE(md->find("Teaching episodes succeeded in 100% [68%, 100%] (8 of 8; "),
            std::string::npos)
      << *md;

  // A scenario the teacher cannot read is refused before anything starts.
  EXPECT_EQ(RunTeacher({"run", scenario, "--set", "protocol.rounds=0", "--out", out}), 2);
  std::filesystem::remove_all(out);
}

// At world.speed = "max" the world holds each action of the robot until the
// person has judged the step before (lockstep): the run is as fast as the
// processes allow, and yet no praise reaches a later step than it judged.
TEST(TeacherRunTest, AtMaxSpeedTheWorldWaitsForEveryJudgement) {
  const std::string out = MakeTempDir();
  ASSERT_FALSE(out.empty());
  const std::string err_path = out + "/stderr.txt";
  // Without do_nothing, which the bridge finishes without asking the robot and
  // so the world cannot hold, every step waits for the person.
  const std::string actions =
      "learner.actions=[\"stand_up\", \"turn_left\", \"turn_right\", \"sit_down\", "
      "\"look_up\"]";
  ASSERT_EQ(
      RunTeacher({"run", SmallScenario(), "--seeds", "2", "--jobs", "2", "--out", out,
                  "--no-progress", "--set", "world.speed=\"max\"", "--set", actions},
                 err_path),
      0);
  auto err = ReadFile(err_path);
  ASSERT_TRUE(err.ok());
  EXPECT_EQ(err->find("reached a later step"), std::string::npos) << *err;
  // Every step moved the robot, so each was held.
  const std::string mark = "lockstep: ";
  const size_t at = err->find(mark);
  ASSERT_NE(at, std::string::npos) << *err;
  const int held = std::atoi(err->c_str() + at + mark.size());
  EXPECT_GT(held, 40) << *err;
  auto csv = ReadFile(out + "/small_sequence.csv");
  ASSERT_TRUE(csv.ok());
  auto rows = ParseCsv(*csv, "small_sequence.csv");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  const auto summary = Summarize(*rows);
  ASSERT_EQ(summary.size(), 3u);
  EXPECT_GT(summary.back().rate, summary.front().rate);

  // Praise by touch is read with the robot's next frame, which a held action
  // delays until the person releases it: the run must not stall on it.
  ASSERT_EQ(
      RunTeacher({"run", SmallScenario(), "--seeds", "1", "--out", out, "--no-progress",
                  "--set", "world.speed=\"max\"", "--set", "teacher.feedback=\"touch\""},
                 err_path),
      0);
  csv = ReadFile(out + "/small_sequence.csv");
  ASSERT_TRUE(csv.ok());
  rows = ParseCsv(*csv, "small_sequence.csv");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  const auto touched = Summarize(*rows);
  ASSERT_EQ(touched.size(), 3u);
  EXPECT_GT(touched.back().rate, touched.front().rate);
  int feedback = 0;
  for (const RoundRow& r : *rows) feedback += r.feedback_given;
  EXPECT_GT(feedback, 0);
  std::filesystem::remove_all(out);
}

// A [learner] aibod refuses is reported in aibod's words by `check` and by
// `run`, before any seed starts a process or a result is written.
TEST(TeacherRunTest, ALearnerAibodRefusesIsReportedBeforeAnythingStarts) {
  const std::string out = MakeTempDir();
  ASSERT_FALSE(out.empty());
  const std::string err_path = out + "/stderr";
  ASSERT_EQ(RunTeacher({"check", SmallScenario()}, err_path), 0);

  ASSERT_EQ(RunTeacher({"check", SmallScenario(), "--set", "learner.alpha=7"}, err_path),
            2);
  auto err = ReadFile(err_path);
  ASSERT_TRUE(err.ok());
  EXPECT_NE(err->find("aibod refuses the scenario's config: learner: td.alpha must be in "
                      "(0, 1], got 7"),
            std::string::npos)
      << *err;

  ASSERT_EQ(RunTeacher({"run", SmallScenario(), "--seeds", "1", "--out", out,
                        "--no-progress", "--set", "learner.fill_unvisited=[\"Nope\"]"},
                       err_path),
            2);
  err = ReadFile(err_path);
  ASSERT_TRUE(err.ok());
  EXPECT_NE(err->find("fill_unvisited names 'Nope', which is not one of the learner's "
                      "sensors"),
            std::string::npos)
      << *err;
  EXPECT_EQ(err->find("seed 1"), std::string::npos) << "no seed started: " << *err;
  EXPECT_FALSE(std::filesystem::exists(out + "/small_sequence.csv"));

  ASSERT_EQ(
      RunTeacher({"check", SmallScenario(), "--aibod", out + "/no-such-aibod"}, err_path),
      1);
  err = ReadFile(err_path);
  ASSERT_TRUE(err.ok());
  EXPECT_NE(err->find("no-such-aibod"), std::string::npos) << *err;
  std::filesystem::remove_all(out);
}

// The shorthands for --set name themselves when their value is refused.
TEST(TeacherRunTest, FeedbackFlagsAreValidatedAsTheirSet) {
  const std::string out = MakeTempDir();
  ASSERT_FALSE(out.empty());
  const std::string err_path = out + "/stderr";
  EXPECT_EQ(RunTeacher({"check", SmallScenario(), "--feedback-delay", "300",
                        "--wrong-feedback", "0.1"},
                       err_path),
            0);
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  for (const Case& c :
       {Case{{"--wrong-feedback", "2"},
             "--wrong-feedback 2: teacher.wrong_feedback: must be in 0..1"},
        Case{{"--feedback-delay", "-5"},
             "--feedback-delay -5: teacher.feedback_delay_ms: must be >= 0"},
        Case{{"--feedback-delay", "300", "--set", "world.speed=\"max\""},
             "--feedback-delay 300: teacher.feedback_delay_ms: a delay needs a finite "
             "world.speed"}}) {
    std::vector<std::string> args = {"check", SmallScenario()};
    args.insert(args.end(), c.args.begin(), c.args.end());
    ExpectRefusal(args, err_path, 2, c.message);
  }
  std::filesystem::remove_all(out);
}

// The small scenario with a dream phase after its evaluation, as phase 3.
std::string WithDreamPhase(const std::string& dir, const std::string& rbf_width) {
  auto text = ReadFile(SmallScenario());
  if (!text.ok()) return "";
  const std::string path = dir + "/dreaming.toml";
  const std::string dream =
      "\n[[protocol.phase]]\nkind = \"dream\"\nrbf = true\nrbf_width = " + rbf_width +
      "\n";
  return WriteFile(path, *text + dream).ok() ? path : "";
}

// A dream phase whose options the learner cannot take is refused by `check`
// and by `run` before any seed starts, naming the file, the phase and why.
TEST(TeacherRunTest, ADreamPhaseTheLearnerRefusesIsReportedBeforeAnythingStarts) {
  const std::string out = MakeTempDir();
  ASSERT_FALSE(out.empty());
  const std::string err_path = out + "/stderr";
  const std::string good = WithDreamPhase(out, "[0.5]");
  ASSERT_FALSE(good.empty());
  EXPECT_EQ(RunTeacher({"check", good}, err_path), 0);

  const std::string bad = WithDreamPhase(out, "[1, 2, 3]");
  ASSERT_FALSE(bad.empty());
  const std::string why =
      bad + ": protocol.phase[3] (dream): rbf_width lists 3 widths for 1 sensors";
  ExpectRefusal({"check", bad}, err_path, 2, why);
  ExpectRefusal({"run", bad, "--seeds", "1", "--out", out, "--no-progress"}, err_path, 2,
                why);
  auto err = ReadFile(err_path);
  ASSERT_TRUE(err.ok());
  EXPECT_EQ(err->find("seed 1"), std::string::npos) << "no seed started: " << *err;
  EXPECT_FALSE(std::filesystem::exists(out + "/small_sequence.csv"));

  ExpectRefusal({"check", WithDreamPhase(out, "[-1]")}, err_path, 2,
                "protocol.phase[3] (dream): rbf_width entries must be finite and >= 0");
  std::filesystem::remove_all(out);
}

// `compare` on two results files the test writes: by name in --out, and by
// path; a missing file and one that is not results are refused naming them.
TEST(TeacherRunTest, CompareShowsTwoRunsSideBySide) {
  const std::string out = MakeTempDir();
  ASSERT_FALSE(out.empty());
  const std::string err_path = out + "/stderr", out_path = out + "/stdout";
  // A: 1, 2, 3 of 4; B: 2, 4, 3 of 4 (compare_test.cc works the figures).
  auto rows = [](std::vector<int> successes) {
    std::vector<RoundRow> v;
    for (size_t i = 0; i < successes.size(); ++i) {
      RoundRow r;
      r.seed = i + 1;
      r.round = 1;
      r.successes = successes[i];
      r.evaluations = 4;
      v.push_back(r);
    }
    return ToCsv(v);
  };
  ASSERT_TRUE(WriteFile(out + "/a.csv", rows({1, 2, 3})).ok());
  ASSERT_TRUE(WriteFile(out + "/b.csv", rows({2, 4, 3})).ok());
  ASSERT_TRUE(WriteFile(out + "/notes.csv", "just some notes\n").ok());

  ASSERT_EQ(
      RunTeacher({"compare", "a", out + "/b.csv", "--out", out}, err_path, out_path), 0);
  auto table = ReadFile(out_path);
  ASSERT_TRUE(table.ok());
  EXPECT_NE(table->find("A: " + out + "/a.csv (3 seeds, K = 4, 1 round)"),
            std::string::npos)
      << *table;
  EXPECT_NE(table->find("    1    50.0%    75.0%   +25.0%   [-31.7%, +81.7%]   [-37.1%, "
                        "+87.1%]"),
            std::string::npos)
      << *table;

  ExpectRefusal({"compare", "a", "missing", "--out", out}, err_path, 1,
                "compare B: cannot read '" + out + "/missing.csv'");
  ExpectRefusal({"compare", out + "/notes.csv", "b", "--out", out}, err_path, 2,
                "compare A: " + out + "/notes.csv:1: expected the header");
  std::filesystem::remove_all(out);
}

// A teacher who reverses every praise and scolding stores a negative final
// entry at the end of the first demonstration; the second demonstration ends
// there by itself, and the person, who disagrees, deletes the entry.
// One seed of the small scenario with every praise and scolding reversed and
// `option` set, its logs kept: the run's stderr and the seed's episode log.
struct KeptRun {
  std::string out, err_path, err, kept, log;
};
void RunReversedAndKept(const std::string& option, KeptRun* run) {
  run->out = MakeTempDir();
  ASSERT_FALSE(run->out.empty());
  run->err_path = run->out + "/stderr";
  ASSERT_EQ(RunTeacher({"run", SmallScenario(), "--seeds", "1", "--out", run->out,
                        "--no-progress", "--keep-logs", "--set",
                        "teacher.wrong_feedback=1.0", "--set", option},
                       run->err_path),
            0);
  auto err = ReadFile(run->err_path);
  ASSERT_TRUE(err.ok());
  run->err = *err;
  run->kept = KeptDir(run->err);
  ASSERT_FALSE(run->kept.empty()) << run->err;
  auto log = ReadFile(run->kept + "/seed-1/episodes.log");
  ASSERT_TRUE(log.ok()) << log.status().ToString();
  run->log = *log;
}

// Every line of `log` for an evaluation episode lacks `mark`.
void ExpectNoEvaluationMarked(const std::string& log, const std::string& mark) {
  std::istringstream lines(log);
  for (std::string line; std::getline(lines, line);) {
    if (line.find(" evaluate ") != std::string::npos) {
      EXPECT_EQ(line.find(mark), std::string::npos) << "evaluation only judges: " << line;
    }
  }
}

TEST(TeacherRunTest, ThePersonDeletesTheEntriesTheRobotWronglyEndsAt) {
  KeptRun run;
  RunReversedAndKept("teacher.remove_wrong_endings=true", &run);
  // Round 1 only evaluates; rounds 2 and 3 each teach twice.
  EXPECT_NE(run.log.find("round 2 teach [no ball] SUCCESS (completed 'greet') removed:"),
            std::string::npos)
      << run.log;
  EXPECT_NE(run.log.find("round 3 teach [no ball] SUCCESS (completed 'greet') removed:"),
            std::string::npos)
      << run.log;
  ExpectNoEvaluationMarked(run.log, " removed:");
  EXPECT_NE(run.err.find("the person deleted "), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("the person deleted 0 "), std::string::npos) << run.err;
  std::filesystem::remove_all(run.kept);

  // Without the option the same teacher deletes nothing.
  ASSERT_EQ(RunTeacher({"run", SmallScenario(), "--seeds", "1", "--out", run.out,
                        "--no-progress", "--set", "teacher.wrong_feedback=1.0"},
                       run.err_path),
            0);
  auto err = ReadFile(run.err_path);
  ASSERT_TRUE(err.ok());
  EXPECT_EQ(err->find("deleted"), std::string::npos) << *err;
  std::filesystem::remove_all(run.out);
}

TEST(TeacherRunTest, ThePersonJudgesTheEndingsTheRobotReachesItself) {
  KeptRun run;
  RunReversedAndKept("teacher.judge_endings=true", &run);
  // The second demonstration ends at the negative entry the reversed praise of
  // the first stored; the person judges that ending (reversed too: fb-wrong).
  EXPECT_NE(run.log.find(
                "round 2 teach [no ball] SUCCESS (completed 'greet') fb-wrong judged:"),
            std::string::npos)
      << run.log;
  ExpectNoEvaluationMarked(run.log, " judged:");
  EXPECT_NE(run.err.find("the person judged "), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("the person judged 0 "), std::string::npos) << run.err;
  // aibod took each as a judgement of the ending, and logged no error.
  auto aibod_log = ReadFile(run.kept + "/seed-1/aibod.log");
  ASSERT_TRUE(aibod_log.ok());
  EXPECT_EQ(aibod_log->find("error"), std::string::npos) << *aibod_log;
  std::filesystem::remove_all(run.kept);
  std::filesystem::remove_all(run.out);
}

}  // namespace
}  // namespace aibo::teacher
