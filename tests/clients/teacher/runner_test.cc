// The runner over many seeds, with the seeds supplied by the test
// (RunOptions::run_seed): every seed's rows are pooled into the results; a
// failing seed, or one whose calls were cancelled under it, fails the run and
// nothing is written; a stalled seed is run again; a stop request returns
// CANCELLED. The real seeds are
// run end to end in teacher_run_test.cc.
#include "clients/teacher/runner.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "clients/teacher/report.h"
#include "clients/teacher/scenario.h"

namespace aibo::teacher {
namespace {

Scenario Small() {
  auto s = LoadScenario(
      std::string(AIBO_SOURCE_DIR) + "/tests/clients/teacher/small_sequence.toml", {});
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? *s : Scenario{};
}

SeedResult Rows(const Scenario& s, uint64_t seed) {
  SeedResult r;
  for (int round = 1; round <= s.protocol.rounds; ++round) {
    r.rows.push_back({.seed = seed,
                      .round = round,
                      .successes = round == 1 ? 1 : 4,
                      .evaluations = 5,
                      .episodes = 10});
  }
  return r;
}

// Waits (bounded) for the run to cancel this seed, then obeys as RunSeed does.
StatusOr<SeedResult> WaitForCancel(const SeedOptions& so) {
  for (int i = 0; i < 200 && !so.cancel->load(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (so.cancel->load()) return CancelledError("run cancelled");
  return InternalError("seed " + std::to_string(so.seed) + " was never cancelled");
}

class RunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char dir[] = "/tmp/teacher-runner-XXXXXX";
    ASSERT_NE(mkdtemp(dir), nullptr);
    out_ = dir;
    options_.seeds = 4;
    options_.jobs = 2;
    options_.out_dir = out_;
    options_.progress = false;
    // The run's own temporary directory goes under a TMPDIR of the test's.
    char tmp[] = "/tmp/teacher-runner-tmp-XXXXXX";
    ASSERT_NE(mkdtemp(tmp), nullptr);
    tmp_ = tmp;
    if (const char* t = getenv("TMPDIR")) saved_tmpdir_ = t;
    setenv("TMPDIR", tmp_.c_str(), 1);
  }
  void TearDown() override {
    if (saved_tmpdir_) {
      setenv("TMPDIR", saved_tmpdir_->c_str(), 1);
    } else {
      unsetenv("TMPDIR");
    }
    std::filesystem::remove_all(out_);
    std::filesystem::remove_all(tmp_);
  }
  // What the runs left in the temporary directory.
  std::vector<std::string> Left() const {
    std::vector<std::string> left;
    for (const auto& e : std::filesystem::recursive_directory_iterator(tmp_)) {
      left.push_back(std::filesystem::relative(e.path(), tmp_).string());
    }
    std::sort(left.begin(), left.end());
    return left;
  }

  bool Wrote() const { return std::filesystem::exists(out_ + "/small_sequence.csv"); }

  Scenario scenario_ = Small();
  std::string out_;
  std::string tmp_;
  std::optional<std::string> saved_tmpdir_;
  RunOptions options_;
};

TEST_F(RunnerTest, EverySeedsRowsArePooledIntoTheResults) {
  options_.run_seed = [&](const SeedOptions& so) -> StatusOr<SeedResult> {
    return Rows(scenario_, so.seed);
  };
  const Status st = RunScenario(scenario_, options_);
  ASSERT_TRUE(st.ok()) << st.ToString();
  auto csv = ReadFile(out_ + "/small_sequence.csv");
  ASSERT_TRUE(csv.ok()) << csv.status().ToString();
  auto rows = ParseCsv(*csv, "small_sequence.csv");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 4u * scenario_.protocol.rounds);
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    EXPECT_EQ(std::count_if(rows->begin(), rows->end(),
                            [&](const RoundRow& r) { return r.seed == seed; }),
              scenario_.protocol.rounds)
        << "seed " << seed;
  }
  EXPECT_TRUE(std::filesystem::exists(out_ + "/small_sequence.md"));
}

TEST_F(RunnerTest, ASeedWhoseCallsWereCancelledUnderItFailsTheRun) {
  // A gRPC call cancelled by a dying peer comes back CANCELLED although
  // nobody stopped the run: that seed failed, it did not obey a stop.
  options_.run_seed = [&](const SeedOptions& so) -> StatusOr<SeedResult> {
    if (so.seed == 3) return CancelledError("GetStatus: Cancelled");
    if (so.seed > 3) return WaitForCancel(so);
    return Rows(scenario_, so.seed);
  };
  const Status st = RunScenario(scenario_, options_);
  ASSERT_FALSE(st.ok()) << "a seed's results are missing, yet the run succeeded";
  EXPECT_NE(st.message().find("seed 3, logs in "), std::string::npos) << st.ToString();
  EXPECT_NE(st.message().find("GetStatus: Cancelled"), std::string::npos)
      << st.ToString();
  EXPECT_FALSE(Wrote()) << "results written without every seed";
}

TEST_F(RunnerTest, TheFirstFailingSeedStopsTheOthersAndNamesItself) {
  options_.run_seed = [&](const SeedOptions& so) -> StatusOr<SeedResult> {
    if (so.seed == 1) return UnavailableError("aibod exited");
    return WaitForCancel(so);
  };
  const Status st = RunScenario(scenario_, options_);
  EXPECT_EQ(st.code(), StatusCode::kUnavailable) << st.ToString();
  EXPECT_NE(st.message().find("seed 1, logs in "), std::string::npos) << st.ToString();
  EXPECT_NE(st.message().find("aibod exited"), std::string::npos) << st.ToString();
  EXPECT_FALSE(Wrote());
}

TEST_F(RunnerTest, AStalledSeedIsRunAgainFromItsStart) {
  // Seed 2 stalls on its first attempt only; the run completes with every
  // seed's rows, and the stalled attempt had its own directory.
  std::atomic<int> attempts{0};
  std::vector<std::string> dirs;
  std::mutex mu;
  options_.run_seed = [&](const SeedOptions& so) -> StatusOr<SeedResult> {
    if (so.seed == 2) {
      {
        std::lock_guard<std::mutex> lock(mu);
        dirs.push_back(so.work_dir);
      }
      if (attempts++ == 0) {
        std::filesystem::create_directories(so.work_dir);
        std::ofstream(so.work_dir + "/episodes.log") << "stalled\n";
        return DeadlineExceededError("no sensor frames after resetting the world");
      }
    }
    return Rows(scenario_, so.seed);
  };
  const Status st = RunScenario(scenario_, options_);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(attempts.load(), 2);
  ASSERT_EQ(dirs.size(), 2u);
  EXPECT_NE(dirs[0], dirs[1])
      << "the retry must not reuse the stalled attempt's directory";
  auto rows = ParseCsv(*ReadFile(out_ + "/small_sequence.csv"), "small_sequence.csv");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  EXPECT_EQ(rows->size(), 4u * scenario_.protocol.rounds);
  EXPECT_TRUE(std::filesystem::exists(dirs[0] + "/episodes.log"))
      << "the stalled attempt's logs are kept";
}

TEST_F(RunnerTest, OnlyStallsAreRetriedAndOnlyAsOftenAsAsked) {
  // Seed 1 fails every attempt: a stall is tried once more than its retries,
  // a process that exited once only; either way the run fails with its code.
  struct Case {
    Status failure;
    int retries;
    int attempts;
  };
  for (const Case& c : {Case{DeadlineExceededError("the robot stalled"), 1, 2},
                        Case{DeadlineExceededError("the robot stalled"), 0, 1},
                        Case{UnavailableError("aibod exited"), 2, 1}}) {
    SCOPED_TRACE(c.failure.ToString() + ", retries " + std::to_string(c.retries));
    options_.seed_retries = c.retries;
    std::atomic<int> attempts{0};
    options_.run_seed = [&](const SeedOptions& so) -> StatusOr<SeedResult> {
      if (so.seed != 1) return WaitForCancel(so);
      ++attempts;
      return c.failure;
    };
    EXPECT_EQ(RunScenario(scenario_, options_).code(), c.failure.code());
    EXPECT_EQ(attempts.load(), c.attempts);
    EXPECT_FALSE(Wrote());
  }
}

TEST_F(RunnerTest, AStopRequestReturnsCancelledAndWritesNothing) {
  std::atomic<bool> stop{true};
  options_.stop = &stop;
  options_.run_seed = WaitForCancel;
  const Status st = RunScenario(scenario_, options_);
  EXPECT_EQ(st.code(), StatusCode::kCancelled) << st.ToString();
  EXPECT_NE(st.message().find("stopped before all seeds ran"), std::string::npos)
      << st.ToString();
  EXPECT_FALSE(Wrote());
}

TEST_F(RunnerTest, AStopExplainsTheSeedsThatFailedBecauseOfIt) {
  // Ctrl-C reaches aibod and the simulator too, so a seed may fail before
  // it sees the run's cancel flag: the run was still stopped, not broken.
  std::atomic<bool> stop{true};
  options_.stop = &stop;
  options_.run_seed = [](const SeedOptions&) -> StatusOr<SeedResult> {
    return UnavailableError("aibod exited (signal 2)");
  };
  const Status st = RunScenario(scenario_, options_);
  EXPECT_EQ(st.code(), StatusCode::kCancelled) << st.ToString();
  EXPECT_FALSE(Wrote());
}

TEST_F(RunnerTest, AFailedRunKeepsTheLogsItHasAndNoEmptyDirectory) {
  // Nothing written: nothing is left behind.
  options_.run_seed = [&](const SeedOptions& so) -> StatusOr<SeedResult> {
    if (so.seed == 1) return UnavailableError("aibo-sim did not start");
    return WaitForCancel(so);
  };
  EXPECT_EQ(RunScenario(scenario_, options_).code(), StatusCode::kUnavailable);
  EXPECT_EQ(Left(), std::vector<std::string>{});

  // A seed that wrote its logs and failed: they are kept where the error says.
  options_.run_seed = [&](const SeedOptions& so) -> StatusOr<SeedResult> {
    if (so.seed != 1) return WaitForCancel(so);
    std::filesystem::create_directories(so.work_dir);
    std::ofstream(so.work_dir + "/aibod.log") << "aibod exited\n";
    return UnavailableError("aibod exited");
  };
  const Status st = RunScenario(scenario_, options_);
  EXPECT_EQ(st.code(), StatusCode::kUnavailable);
  const std::vector<std::string> left = Left();
  ASSERT_EQ(left.size(), 3u) << ::testing::PrintToString(left);
  EXPECT_EQ(left[0].rfind("aibo-teacher-", 0), 0u) << left[0];
  EXPECT_EQ(left[2], left[0] + "/seed-1/aibod.log");
  EXPECT_NE(st.message().find("logs in " + tmp_ + "/" + left[0] + "/seed-1"),
            std::string::npos)
      << st.ToString();
}

}  // namespace
}  // namespace aibo::teacher
