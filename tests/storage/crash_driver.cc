// Crash-test driver: appends to a store until killed, printing "ack <seq>" for
// every record once it is committed. Usage: storage_crash_driver <db> <seed>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "storage/sqlite_store.h"
#include "tests/storage/world.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s <db> <seed>\n", argv[0]);
    return 2;
  }
  using namespace aibo::storage;
  StoreOptions so;
  so.max_batch_delay = std::chrono::milliseconds(2);
  so.check_integrity = false;
  auto store = SqliteStore::Open(argv[1], testing::TestConfig(), so);
  if (!store.ok()) {
    std::fprintf(stderr, "open: %s\n", store.status().ToString().c_str());
    return 1;
  }
  RecorderOptions ro;
  ro.writer.snapshot_every = 300;
  aibo::learning::LearnerOptions lo;
  lo.seed = std::strtoull(argv[2], nullptr, 10);
  auto rec = Recorder::Create(store->get(), lo, ro);
  if (!rec.ok()) {
    std::fprintf(stderr, "recover: %s\n", rec.status().ToString().c_str());
    return 1;
  }
  std::printf("ready %llu\n", static_cast<unsigned long long>((*store)->last_seq()));
  std::fflush(stdout);
  testing::World world(lo.seed * 7919);
  for (int i = 0; i < 2000000; ++i) {
    aibo::Status s = world.Step(rec->get(), {});
    if (!s.ok()) {
      std::fprintf(stderr, "step: %s\n", s.ToString().c_str());
      return 1;
    }
    // Acknowledge what is committed so far: committed_seq() only grows once a
    // transaction is durable. write(2), not stdio, so nothing sits in a buffer
    // when the kill comes.
    static uint64_t reported = 0;
    const uint64_t c = (*store)->committed_seq();
    if (c != reported) {
      char buf[48];
      const int n = std::snprintf(buf, sizeof buf, "ack %llu\n",
                                  static_cast<unsigned long long>(c));
      if (::write(1, buf, static_cast<size_t>(n)) != n) return 1;
      reported = c;
    }
  }
  return 0;
}
