// End to end: aibo-teacher runs a small scenario with two seeds through the
// real aibo-sim, rcode-bridge and aibod, and writes the CSV, the Markdown
// table and the plot; the robot must have learnt (last round above the first).
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "clients/teacher/report.h"

extern char** environ;

namespace aibo::teacher {
namespace {

int RunTeacher(std::vector<std::string> args) {
  args.insert(args.begin(), AIBO_TEACHER_BIN);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, AIBO_TEACHER_BIN, nullptr, nullptr, argv.data(), environ) != 0) {
    return -1;
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

TEST(TeacherRunTest, SmallScenarioLearnsAndWritesTableAndPlot) {
  char dir[] = "/tmp/teacher-run-XXXXXX";
  ASSERT_NE(mkdtemp(dir), nullptr);
  const std::string out(dir);
  const std::string scenario =
      std::string(AIBO_SOURCE_DIR) + "/tests/teacher/small_sequence.toml";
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
  int commands = 0;
  for (const RoundRow& r : *rows) commands += r.teaching_commands;
  EXPECT_GT(commands, 0);
  auto md = ReadFile(out + "/small_sequence.md");
  ASSERT_TRUE(md.ok());
  EXPECT_NE(md->find("| 3 |"), std::string::npos) << *md;

  // A scenario the teacher cannot read is refused before anything starts.
  EXPECT_EQ(RunTeacher({"run", scenario, "--set", "protocol.rounds=0", "--out", out}), 2);
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace aibo::teacher
