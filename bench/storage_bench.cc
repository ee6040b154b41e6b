// Storage benchmark: append throughput and acknowledgement latency at the
// durable settings (WAL, synchronous=FULL), and recovery time for a log of
// N transitions (default 10^6) with and without a recent snapshot, and when
// re-deriving under a changed discretization and memory length.
//
// Usage: storage_bench [transitions] [directory]
// Prints medians / p50 / p99; a small harness rather than Google Benchmark
// because latency percentiles and one-shot recovery times are the figures.
#include <sqlite3.h>
#include <stdlib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "learning/learner_config.h"
#include "learning/rng.h"
#include "storage/recorder.h"
#include "storage/sqlite_store.h"
#include "tests/storage/world.h"

namespace {

using aibo::Status;
using namespace aibo::storage;
namespace learning = aibo::learning;
using Clock = std::chrono::steady_clock;

// The storage tests' learner config and frames.
using aibo::storage::testing::RandomFrame;
using aibo::storage::testing::TestConfig;

// The bench stops at the first error: its figures would mean nothing after one.
template <typename T>
T Must(aibo::StatusOr<T> s) {
  if (!s.ok()) {
    std::fprintf(stderr, "storage_bench: %s\n", s.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(s).value();
}

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1,
                    static_cast<size_t>(p * static_cast<double>(v.size())))];
}

// A person driving the learner: frames, mostly policy choices, some commands,
// feedback now and then.
Status Step(Recorder* rec, learning::Rng* rng, uint64_t* transitions) {
  const AckCallback done;
  std::vector<double> raw = RandomFrame(rng);
  auto s = rec->Observe(raw, done);
  if (!s.ok()) return s.status();
  *transitions += s->transition;
  if (s->episode_ended) return Status::Ok();
  const uint64_t roll = rng->Next() % 1000;
  if (roll < 10) return rec->Praise(done).status();
  if (roll < 20) return rec->Scold(done).status();
  if (roll < 200) {
    return rec->Act(rec->learner().actions().at(static_cast<int>(rng->Next() % 24)),
                    learning::ActionSource::kPerson, done);
  }
  return rec->Choose(done).status();
}

std::vector<LogRecord> MakeRecords(size_t n) {
  // Realistic records: taken from a learner run, without a store.
  std::vector<LogRecord> out;
  auto learner = Must(learning::MakeLearner(TestConfig(), {}));
  learning::Rng rng(3);
  learning::Choice choice;
  while (out.size() < n) {
    std::vector<double> raw = RandomFrame(&rng);
    auto s = learner->Observe(raw);
    LogRecord f;
    f.kind = RecordKind::kFrame;
    f.episode = 1 + out.size() / 200;
    f.raw = raw;
    f.transition = s->transition;
    f.state = s->state;
    f.previous = s->previous;
    out.push_back(std::move(f));
    (void)learner->ChooseInto(&choice);
    LogRecord a;
    a.kind = RecordKind::kAct;
    a.episode = 1 + out.size() / 200;
    a.action = choice.action;
    a.probabilities = choice.probabilities;
    out.push_back(std::move(a));
  }
  out.resize(n);
  return out;
}

void AppendBench(const std::string& dir) {
  const std::string path = dir + "/append.db";
  auto store = Must(SqliteStore::Open(path, TestConfig()));
  const std::vector<LogRecord> records = MakeRecords(400000);

  // Sustained throughput: as fast as the caller can append.
  std::atomic<size_t> acked{0};
  const auto t0 = Clock::now();
  for (const LogRecord& r : records) {
    store->Append(r, [&acked](const Status& s) {
      if (s.ok()) acked.fetch_add(1, std::memory_order_relaxed);
    });
  }
  (void)store->Flush();
  const double secs = Seconds(Clock::now() - t0);
  std::printf(
      "append, saturated: %zu records (frames with 2 raw values, actions with 24 "
      "probabilities) in %.3f s = %.0f records/s, %zu acknowledged\n",
      records.size(), secs, static_cast<double>(records.size()) / secs, acked.load());

  // Acknowledgement latency at a steady 50,000 records/s (a burst of 50 every ms).
  for (double rate : {1000.0, 50000.0}) {
    std::mutex mu;
    std::vector<double> latencies;
    latencies.reserve(200000);
    const size_t total = static_cast<size_t>(rate * 4);  // four seconds
    const size_t burst = std::max<size_t>(1, static_cast<size_t>(rate / 1000));
    const auto start = Clock::now();
    for (size_t i = 0; i < total; i += burst) {
      std::this_thread::sleep_until(
          start + std::chrono::microseconds(static_cast<int64_t>(1e6 * i / rate)));
      for (size_t j = i; j < std::min(total, i + burst); ++j) {
        const auto sent = Clock::now();
        store->Append(records[j % records.size()], [&, sent](const Status&) {
          const double ms = 1e3 * Seconds(Clock::now() - sent);
          std::lock_guard<std::mutex> lk(mu);
          latencies.push_back(ms);
        });
      }
    }
    (void)store->Flush();
    std::printf(
        "ack latency at %.0f records/s: p50 %.2f ms, p99 %.2f ms, max %.2f ms "
        "(%zu records)\n",
        rate, Percentile(latencies, 0.5), Percentile(latencies, 0.99),
        Percentile(latencies, 1.0), latencies.size());
  }
}

void RecoveryBench(const std::string& dir, uint64_t transitions) {
  const std::string path = dir + "/recovery.db";
  uint64_t live = 0;
  {
    auto store = Must(SqliteStore::Open(path, TestConfig()));
    RecorderOptions ro;
    ro.writer.snapshot_every = 0;
    auto rec = Must(Recorder::Create(store.get(), {}, ro));
    learning::Rng rng(7);
    const auto t0 = Clock::now();
    uint64_t done = 0;
    bool snapped = false;
    while (done < transitions) {
      if (!Step(rec.get(), &rng, &done).ok()) std::abort();
      if (!snapped && done + 10000 >= transitions) {
        rec->Snapshot();
        snapped = true;
      }
    }
    (void)store->Flush();
    live = rec->learner().Fingerprint();
    std::printf(
        "built a log of %llu records (%llu transitions) in %.1f s through the "
        "Recorder; %zu states\n",
        static_cast<unsigned long long>(store->last_seq()),
        static_cast<unsigned long long>(done), Seconds(Clock::now() - t0),
        rec->learner().q_table()->num_states());
  }
  std::printf("database: %.1f MB\n",
              static_cast<double>(std::filesystem::file_size(path)) / 1e6);

  auto time_recover = [&](const learning::LearnerConfig& config, bool ignore_snapshots,
                          const char* what) {
    const auto t0 = Clock::now();
    StoreOptions so;
    auto store = Must(SqliteStore::Open(path, config, so));
    const double open_s = Seconds(Clock::now() - t0);
    auto learner = Must(learning::MakeLearner(config, {}));
    RecoverOptions opts;
    opts.ignore_snapshots = ignore_snapshots;
    const auto t1 = Clock::now();
    auto stats = Recover(store.get(), learner.get(), opts);
    const double rec_s = Seconds(Clock::now() - t1);
    if (!stats.ok()) {
      std::printf("%s: %s\n", what, stats.status().ToString().c_str());
      return;
    }
    std::printf(
        "%s: open + quick_check %.2f s, recover %.2f s (%llu records replayed, "
        "snapshot %s); matches the live learner: %s\n",
        what, open_s, rec_s, static_cast<unsigned long long>(stats->replayed),
        stats->used_snapshot ? "used" : "none",
        learner->Fingerprint() == live ? "yes" : "n/a (other config)");
  };
  time_recover(TestConfig(), false, "recovery with a recent snapshot");
  time_recover(TestConfig(), true, "recovery without a snapshot (whole log)");
  learning::LearnerConfig changed = TestConfig(2);
  changed.sensors[1].discretizer = *learning::Discretizer::EqualWidth(100, 900, 8);
  time_recover(changed, false, "re-derivation under a new discretization and memory 2");
}

}  // namespace

int main(int argc, char** argv) {
  const uint64_t transitions = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 1000000;
  std::string dir;
  if (argc > 2) {
    dir = argv[2];
  } else {
    std::string tmpl =
        (std::filesystem::temp_directory_path() / "storage_bench_XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) return 1;
    dir = tmpl;
  }
  std::printf("storage_bench in %s (SQLite %s)\n", dir.c_str(), sqlite3_libversion());
  AppendBench(dir);
  RecoveryBench(dir, transitions);
  if (argc <= 2) std::filesystem::remove_all(dir);
  return 0;
}
