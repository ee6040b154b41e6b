// kill -9 of a process that is appending: after each restart every acknowledged
// record is there, no partial episode is visible as finished, and the recovered
// Q-table equals a clean replay of the log.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <map>
#include <memory>
#include <random>
#include <string>

#include "common/child_process.h"
#include "storage/recorder.h"
#include "storage/sqlite_store.h"
#include "tests/storage/test_util.h"
#include "tests/storage/world.h"

namespace aibo::storage {
namespace {

struct DriverRun {
  bool ready = false;
  uint64_t max_ack = 0;
  std::string output;
};

// Starts the driver, kills it with SIGKILL `after` the moment it is ready, and
// returns what it acknowledged before dying.
DriverRun RunAndKill(const std::string& db, uint64_t seed,
                     std::chrono::milliseconds after) {
  ChildOptions o;
  o.args = {db, std::to_string(seed)};
  o.stdout_to = ChildOptions::Stdout::kPipe;
  StatusOr<std::unique_ptr<ChildProcess>> started =
      ChildProcess::Start(AIBO_CRASH_DRIVER, std::move(o));
  DriverRun run;
  if (!started.ok()) {
    ADD_FAILURE() << started.status().ToString();
    return run;
  }
  ChildProcess& driver = **started;
  auto deadline = std::chrono::steady_clock::time_point::max();
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  bool killed = false;
  while (true) {
    const auto now = std::chrono::steady_clock::now();
    if (!killed && (now >= deadline || now >= give_up)) {
      driver.Signal(SIGKILL);
      killed = true;
    }
    StatusOr<std::string> read =
        driver.ReadLine(std::chrono::milliseconds(killed ? 1000 : 5));
    if (read.status().code() == StatusCode::kDeadlineExceeded) {
      if (killed) break;
      continue;
    }
    if (!read.ok()) break;  // the driver is gone and the pipe drained
    const std::string& line = *read;
    run.output += line + "\n";
    if (line.rfind("ready", 0) == 0 && !run.ready) {
      run.ready = true;
      deadline = std::chrono::steady_clock::now() + after;
    } else if (line.rfind("ack ", 0) == 0) {
      run.max_ack = std::max<uint64_t>(run.max_ack, std::stoull(line.substr(4)));
    }
  }
  EXPECT_EQ(driver.Wait(), -SIGKILL)
      << "the driver ended on its own: " << run.output.substr(0, 400);
  return run;
}

class storage_CrashTest : public testing::TempDirTest {};

TEST_F(storage_CrashTest, KillNineWhileAppendingLosesNothingAcknowledged) {
  std::mt19937 rng(20261213);
  const std::string db = Path("aibo.db");
  uint64_t total_acked = 0;
  int from_snapshot = 0;
  for (int round = 0; round < 24; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    const auto after = std::chrono::milliseconds(20 + rng() % 400);
    DriverRun run = RunAndKill(db, 1 + round, after);
    ASSERT_TRUE(run.ready) << run.output;

    StoreOptions options;
    options.check_integrity = true;
    auto store = SqliteStore::Open(db, testing::TestConfig(), options);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    std::vector<LogRecord> log = testing::ReadAll(**store);
    ASSERT_GE(log.size(), run.max_ack) << "an acknowledged record is missing";
    for (size_t i = 0; i < log.size(); ++i) ASSERT_EQ(log[i].seq, i + 1);
    total_acked += run.max_ack;

    // Finished exactly when the log holds the record that closes the episode.
    std::map<uint64_t, bool> closed;
    for (const LogRecord& r : log) {
      if (!r.in_episode()) continue;  // deletions, judgements of endings: no episode
      closed[r.episode] = closed[r.episode] || r.ends_episode();
    }
    auto episodes = (*store)->Episodes();
    ASSERT_TRUE(episodes.ok());
    ASSERT_EQ(episodes->size(), closed.size());
    for (const EpisodeInfo& e : *episodes) EXPECT_EQ(e.finished, closed[e.id]) << e.id;

    auto rec = Recorder::Create(store->get(), {});
    ASSERT_TRUE(rec.ok()) << rec.status().ToString();
    from_snapshot += (*rec)->recovery().used_snapshot;
    EXPECT_EQ((*rec)->recovery().replay.skipped, 0u)
        << (*rec)->recovery().replay.first_skip;
    testing::ExpectSameLearning((*rec)->learner(),
                                *testing::CleanReplay(**store, testing::TestConfig()));
  }
  EXPECT_GT(total_acked, 0u);
  EXPECT_GT(from_snapshot, 0) << "no round recovered from a snapshot";
}

}  // namespace
}  // namespace aibo::storage
