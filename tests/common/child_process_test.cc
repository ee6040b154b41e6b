#include "common/child_process.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace aibo {
namespace {

using std::chrono::milliseconds;

std::unique_ptr<ChildProcess> Shell(
    const std::string& script, ChildOptions::Stdout out = ChildOptions::Stdout::kPipe,
    const std::string& stderr_path = "") {
  ChildOptions o;
  o.args = {"-c", script};
  o.stdout_to = out;
  o.stderr_path = stderr_path;
  StatusOr<std::unique_ptr<ChildProcess>> c =
      ChildProcess::Start("/bin/sh", std::move(o));
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return c.ok() ? std::move(*c) : nullptr;
}

// The child's next stdout line, or "?" when there is none within 5 s.
std::string LineOf(ChildProcess& c) {
  StatusOr<std::string> line = c.ReadLine(milliseconds(5000));
  return line.ok() ? *line : "?";
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ChildProcessTest, ReadsLinesAndTheExitCode) {
  auto c = Shell("echo first; printf 'second\\nthird'; exit 3");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->name(), "sh");
  EXPECT_EQ(LineOf(*c), "first");
  EXPECT_EQ(LineOf(*c), "second");
  // An unfinished last line is not a line; the end of stdout says so.
  EXPECT_EQ(c->ReadLine(milliseconds(5000)).status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(c->Wait(), 3);
  EXPECT_EQ(c->Wait(), 3);
  EXPECT_FALSE(c->Running());
}

TEST(ChildProcessTest, ReadLineGivesUpAtItsDeadline) {
  auto c = Shell("exec sleep 30");  // exec: SIGTERM reaches the sleep itself
  ASSERT_NE(c, nullptr);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(c->ReadLine(milliseconds(100)).status().code(),
            StatusCode::kDeadlineExceeded);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  EXPECT_TRUE(c->Running());
  EXPECT_EQ(c->Stop(), -SIGTERM);
}

TEST(ChildProcessTest, ReadLineWithoutAPipeIsUnavailable) {
  auto c = Shell("exit 0", ChildOptions::Stdout::kInherit);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->ReadLine(milliseconds(100)).status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(c->Wait(), 0);
}

TEST(ChildProcessTest, StopsByItsPid) {
  auto c = Shell("echo $$; exec sleep 30");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(LineOf(*c), std::to_string(c->pid()));
  EXPECT_EQ(kill(c->pid(), SIGTERM), 0);
  EXPECT_EQ(c->Wait(), -SIGTERM);
}

TEST(ChildProcessTest, AChildThatIgnoresSigtermGetsSigkill) {
  auto c = Shell("trap '' TERM; echo ready; while :; do sleep 0.05; done");
  ASSERT_NE(c, nullptr);
  ASSERT_EQ(LineOf(*c), "ready");
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(c->Stop(milliseconds(300)), -SIGKILL);
  EXPECT_GE(std::chrono::steady_clock::now() - start, milliseconds(300));
}

TEST(ChildProcessTest, AMissingBinaryIsNotFoundAndNamed) {
  StatusOr<std::unique_ptr<ChildProcess>> c =
      ChildProcess::Start("/nonexistent/aibo-no-such-binary");
  ASSERT_EQ(c.status().code(), StatusCode::kNotFound);
  EXPECT_NE(c.status().message().find("/nonexistent/aibo-no-such-binary"),
            std::string::npos);
  c = ChildProcess::Start("aibo-no-such-binary-in-path");
  ASSERT_EQ(c.status().code(), StatusCode::kNotFound);
  EXPECT_NE(c.status().message().find("aibo-no-such-binary-in-path"), std::string::npos);
}

TEST(ChildProcessTest, FindsABareNameInPath) {
  ChildOptions o;
  o.args = {"-c", "exit 4"};
  StatusOr<std::unique_ptr<ChildProcess>> c = ChildProcess::Start("sh", std::move(o));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ((*c)->Wait(), 4);
}

TEST(ChildProcessTest, AppendsStderrAndStdoutWithItToTheFile) {
  const std::string log = std::filesystem::temp_directory_path() /
                          ("aibo-child-test-" + std::to_string(getpid()) + ".log");
  std::filesystem::remove(log);
  auto c = Shell("echo out; echo err >&2", ChildOptions::Stdout::kWithStderr, log);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->Wait(), 0);
  c = Shell("echo again >&2", ChildOptions::Stdout::kPipe, log);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->Wait(), 0);
  EXPECT_EQ(Slurp(log), "out\nerr\nagain\n");
  std::filesystem::remove(log);
}

TEST(ChildProcessTest, AppendsStdoutToItsOwnFileKeepingAnUnfinishedLine) {
  const std::string base = std::filesystem::temp_directory_path() /
                           ("aibo-child-test-" + std::to_string(getpid()));
  const std::string out = base + ".out", err = base + ".err";
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  ChildOptions o;
  o.args = {"-c", "echo one; printf two; echo bad >&2"};
  o.stdout_to = ChildOptions::Stdout::kFile;
  o.stdout_path = out;
  o.stderr_path = err;
  StatusOr<std::unique_ptr<ChildProcess>> c =
      ChildProcess::Start("/bin/sh", std::move(o));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ((*c)->Wait(), 0);
  EXPECT_EQ(Slurp(out), "one\ntwo");
  EXPECT_EQ(Slurp(err), "bad\n");
  std::filesystem::remove(out);
  std::filesystem::remove(err);
}

TEST(ChildProcessTest, GivesTheEnvironmentAndANullStdin) {
  ChildOptions o;
  o.args = {"-c", "echo \"$AIBO_CHILD_TEST\"; read line; echo \"read $?\""};
  o.environment = std::vector<std::string>{"AIBO_CHILD_TEST=given"};
  o.stdout_to = ChildOptions::Stdout::kPipe;
  StatusOr<std::unique_ptr<ChildProcess>> c =
      ChildProcess::Start("/bin/sh", std::move(o));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(LineOf(**c), "given");
  EXPECT_EQ(LineOf(**c), "read 1");  // EOF at once
  EXPECT_EQ((*c)->Wait(), 0);
}

TEST(ChildProcessTest, TheChildStartsWithNoSignalBlocked) {
  sigset_t term, old;
  sigemptyset(&term);
  sigaddset(&term, SIGTERM);
  ASSERT_EQ(pthread_sigmask(SIG_BLOCK, &term, &old), 0);
  auto c = Shell("echo ready; exec sleep 30");
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  ASSERT_NE(c, nullptr);
  ASSERT_EQ(LineOf(*c), "ready");
  EXPECT_EQ(c->Stop(milliseconds(5000)), -SIGTERM);
}

TEST(ChildProcessTest, TheDestructorKillsARunningChild) {
  pid_t pid = -1;
  {
    auto c = Shell("exec sleep 30");
    ASSERT_NE(c, nullptr);
    pid = c->pid();
  }
  EXPECT_NE(kill(pid, 0), 0);  // reaped: no such process
}

}  // namespace
}  // namespace aibo
