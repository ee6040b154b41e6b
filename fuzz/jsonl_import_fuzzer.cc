// JSONL import (storage/export.h) of any text into a fresh SQLite store, then
// recovery of a learner from what it accepted: neither may crash, and what
// the import took must read back. The store lives in one temporary directory
// made at start and removed at exit; its clock is fixed.
#include <stdlib.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>

#include "fuzz/fuzz_check.h"
#include "learning/clock.h"
#include "learning/thesis_settings.h"
#include "storage/export.h"
#include "storage/recorder.h"
#include "storage/sqlite_store.h"

using aibo::fuzz::Check;
namespace storage = aibo::storage;

namespace {

struct TempDir {
  TempDir() {
    std::string tmpl =
        (std::filesystem::temp_directory_path() / "aibo_jsonl_fuzz_XXXXXX").string();
    Check(mkdtemp(tmpl.data()) != nullptr, "cannot make a temporary directory");
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
  std::filesystem::path path;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static TempDir dir;
  static const aibo::learning::LearnerConfig config =
      aibo::learning::BehaviourSequenceConfig();
  static const aibo::learning::ManualClock clock(1'700'000'000'000'000);
  const std::string db = (dir.path / "aibo.db").string();
  {
    storage::StoreOptions options;
    options.max_batch_delay = std::chrono::microseconds(0);
    options.check_integrity = false;
    options.durable = false;
    options.clock = &clock;
    auto store = storage::SqliteStore::Open(db, config, options);
    Check(store.ok(), "cannot open a fresh store: " + store.status().ToString());
    std::istringstream in{std::string(aibo::fuzz::AsText(data, size))};
    if (storage::ImportJsonl(&in, store->get()).ok()) {
      uint64_t read = 0;
      const aibo::Status s = (*store)->ReadLog(0, [&](const storage::LogRecord&) {
        ++read;
        return aibo::Status::Ok();
      });
      Check(s.ok() && read == (*store)->committed_seq(),
            "imported records do not read back");
      // Recovery may refuse what the import took, but must not crash on it.
      (void)storage::Recorder::Create(store->get(), {});
    }
  }
  std::error_code ignored;
  for (const char* suffix : {"", "-wal", "-shm", ".lock"})
    std::filesystem::remove(db + suffix, ignored);
  return 0;
}
