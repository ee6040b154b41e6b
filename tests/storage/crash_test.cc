// kill -9 of a process that is appending: after each restart every acknowledged
// record is there, no partial episode is visible as finished, and the recovered
// Q-table equals a clean replay of the log.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <random>
#include <string>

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
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], 1);
    close(fds[0]);
    close(fds[1]);
    const std::string s = std::to_string(seed);
    execl(AIBO_CRASH_DRIVER, AIBO_CRASH_DRIVER, db.c_str(), s.c_str(), nullptr);
    _exit(127);
  }
  close(fds[1]);
  DriverRun run;
  auto deadline = std::chrono::steady_clock::time_point::max();
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  std::string pending;
  bool killed = false;
  while (true) {
    const auto now = std::chrono::steady_clock::now();
    if (!killed && (now >= deadline || now >= give_up)) {
      kill(pid, SIGKILL);
      killed = true;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int wait_ms = killed ? 1000 : 5;
    if (poll(&p, 1, wait_ms) <= 0) {
      if (killed) break;
      continue;
    }
    char buf[4096];
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n <= 0) break;  // the driver is gone and the pipe drained
    pending.append(buf, static_cast<size_t>(n));
    size_t nl;
    while ((nl = pending.find('\n')) != std::string::npos) {
      const std::string line = pending.substr(0, nl);
      pending.erase(0, nl + 1);
      run.output += line + "\n";
      if (line.rfind("ready", 0) == 0 && !run.ready) {
        run.ready = true;
        deadline = std::chrono::steady_clock::now() + after;
      } else if (line.rfind("ack ", 0) == 0) {
        run.max_ack = std::max<uint64_t>(run.max_ack, std::stoull(line.substr(4)));
      }
    }
  }
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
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
