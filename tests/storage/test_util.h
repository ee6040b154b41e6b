// Helpers for the storage tests: a fresh temporary directory per test, file
// bytes for "left untouched" checks, clean replays to compare against, and an
// episode to delete.
#ifndef AIBO_TESTS_STORAGE_TEST_UTIL_H_
#define AIBO_TESTS_STORAGE_TEST_UTIL_H_

#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "learning/learner_config.h"
#include "storage/replay.h"
#include "storage/sqlite_store.h"
#include "storage/store.h"

namespace aibo::storage::testing {

class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl =
        (std::filesystem::temp_directory_path() / "aibo_storage_XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  std::filesystem::path dir_;
};

// Durable settings with a 1 ms batching window, so tests do not wait for it.
inline StoreOptions FastOptions() {
  StoreOptions o;
  o.max_batch_delay = std::chrono::milliseconds(1);
  return o;
}

inline std::string FileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline std::vector<LogRecord> ReadAll(const Store& store) {
  std::vector<LogRecord> out;
  Status s = store.ReadLog(0, [&](const LogRecord& r) {
    out.push_back(r);
    return Status::Ok();
  });
  EXPECT_TRUE(s.ok()) << s.ToString();
  return out;
}

// A learner built from `config` that replayed the whole log from the start;
// with `clock` (which must outlive it), reading the records' times from it.
inline std::unique_ptr<learning::Learner> CleanReplay(
    const Store& store, const learning::LearnerConfig& config, bool strict = true,
    learning::ReplayClock* clock = nullptr) {
  auto learner = learning::MakeLearner(config, {.clock = clock});
  EXPECT_TRUE(learner.ok());
  std::vector<LogRecord> records = ReadAll(store);
  if (strict) {
    Status s = ReplayInto(learner->get(), records, clock);
    EXPECT_TRUE(s.ok()) << s.ToString();
  } else {
    std::unordered_set<uint64_t> deleted;
    for (const LogRecord& r : records) {
      if (r.kind == RecordKind::kDeleteEpisode) deleted.insert(r.target);
    }
    Replayer replayer(learner->get(), deleted);
    EXPECT_TRUE(replayer.ApplyAll(records, false).ok());
  }
  return std::move(*learner);
}

// The first finished, successful episode with more than `min_transitions`
// transitions: the one the deletion tests delete. 0 when there is none.
inline uint64_t SuccessfulEpisode(const Store& store, uint64_t min_transitions) {
  auto episodes = store.Episodes();
  EXPECT_TRUE(episodes.ok()) << episodes.status().ToString();
  if (!episodes.ok()) return 0;
  for (const EpisodeInfo& e : *episodes) {
    if (e.finished && e.transitions > min_transitions &&
        e.outcome == learning::Outcome::kSuccess) {
      return e.id;
    }
  }
  return 0;
}

inline void ExpectSameLearning(const learning::Learner& a, const learning::Learner& b) {
  EXPECT_EQ(a.Fingerprint(), b.Fingerprint());
  ASSERT_NE(a.q_table(), nullptr);
  EXPECT_TRUE(a.q_table()->Equals(*b.q_table()));
  EXPECT_GT(a.q_table()->num_states(), 0u);
}

}  // namespace aibo::storage::testing

#endif  // AIBO_TESTS_STORAGE_TEST_UTIL_H_
