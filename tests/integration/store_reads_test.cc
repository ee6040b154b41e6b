// Viewers' reads of the store through the real aibod: Export streams a log of
// several chunks that add up, byte for byte, to the store's own export of the
// same file, and ListEpisodes and Export go on while the brain writes.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "server/daemon_config.h"
#include "storage/export.h"
#include "storage/sqlite_store.h"
#include "tests/integration/daemon_harness.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;

constexpr size_t kChunk = 64 * 1024;

// Links the robot and switches to online, where every frame and action is
// logged.
void GoOnline(Daemon& daemon) {
  auto control = v1::Control::NewStub(daemon.channel());
  for (int i = 0; i < 2000 && !StatusOf(control.get()).robot_linked(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(SetModeOn(control.get(), "online").ok());
}

// One frame and the action it brings; false when none came.
bool RoundTrip(FakeRobot& robot, int i) {
  robot.Frame(i % 2, 100 + (i * 37) % 800, static_cast<uint64_t>(i));
  std::optional<v1::RobotCommand> cmd = robot.NextAction();
  if (!cmd) return false;
  robot.Finished(cmd->action().command_id());
  return true;
}

// The export's chunks, appended to *data, and each chunk's size.
grpc::Status Export(const std::shared_ptr<grpc::Channel>& channel,
                    const std::string& format, std::string* data,
                    std::vector<size_t>* sizes = nullptr) {
  auto control = v1::Control::NewStub(channel);
  grpc::ClientContext ctx;
  v1::ExportRequest req;
  req.set_format(format);
  auto reader = control->Export(&ctx, req);
  v1::ExportChunk chunk;
  data->clear();
  while (reader->Read(&chunk)) {
    *data += chunk.data();
    if (sizes != nullptr) sizes->push_back(chunk.data().size());
  }
  return reader->Finish();
}

TEST(StoreReadsTest, ExportStreamsChunksThatAddUpToTheStoresOwnExport) {
  TempDir dir("aibod-reads");
  const std::string state = dir.Path("state");
  std::string streamed;
  std::vector<size_t> sizes;
  server::DaemonConfig config;
  {
    DaemonOptions o;
    o.state_dir = state;
    Daemon daemon(o);
    ASSERT_TRUE(daemon.ok());
    ASSERT_TRUE(server::LoadDaemonConfigFile(daemon.config_path(), &config).ok());
    {
      FakeRobot robot(daemon.channel());
      GoOnline(daemon);
      for (int i = 0; i < 400; ++i) ASSERT_TRUE(RoundTrip(robot, i)) << "frame " << i;
    }
    // The robot is gone; once two exports agree, everything it caused is
    // committed and the log stays as it is.
    std::string previous;
    for (int i = 0; i < 50; ++i) {
      sizes.clear();
      grpc::Status s = Export(daemon.channel(), "jsonl", &streamed, &sizes);
      ASSERT_TRUE(s.ok()) << s.error_message();
      if (streamed == previous) break;
      previous = streamed;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    EXPECT_EQ(daemon.Stop(), 0);
  }
  // Several chunks, each a whole chunk but the last.
  ASSERT_GE(sizes.size(), 3u) << streamed.size() << " bytes";
  for (size_t i = 0; i + 1 < sizes.size(); ++i)
    EXPECT_EQ(sizes[i], kChunk) << "chunk " << i;
  EXPECT_GT(sizes.back(), 0u);
  EXPECT_LE(sizes.back(), kChunk);

  // What the store writes of itself, whole, once aibod is gone.
  auto store = storage::SqliteStore::Open(state + "/aibod.db", config.learner);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  std::ostringstream whole;
  ASSERT_TRUE(storage::ExportJsonl(**store, &whole).ok());
  EXPECT_TRUE(whole.str() == streamed)
      << "streamed " << streamed.size() << " bytes, the store's export "
      << whole.str().size();
}

// The records of a JSONL export are 1..n, none missing: one state of the log.
bool ConsecutiveRecords(const std::string& jsonl, uint64_t* records) {
  std::istringstream in(jsonl);
  std::string line;
  uint64_t next = 1;
  while (std::getline(in, line)) {
    if (line.find("\"type\":\"record\"") == std::string::npos) continue;
    const auto at = line.find("\"seq\":");
    if (at == std::string::npos || std::stoull(line.substr(at + 6)) != next) return false;
    ++next;
  }
  *records = next - 1;
  return true;
}

TEST(StoreReadsTest, ListingsAndExportsGoOnWhileTheBrainWrites) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  FakeRobot robot(daemon.channel());
  GoOnline(daemon);
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(RoundTrip(robot, i));

  std::atomic<bool> reading{true};
  std::atomic<int> trips{0};
  std::thread writer([&] {
    for (int i = 100; reading.load(); ++i) {
      if (!RoundTrip(robot, i)) return;
      ++trips;
    }
  });
  std::vector<std::thread> readers;
  std::atomic<int> failures{0}, inconsistent{0};
  std::atomic<uint64_t> most_records{0};
  // Two, as many exports as aibod runs at once (a third would be refused
  // with RESOURCE_EXHAUSTED, by design).
  for (int t = 0; t < 2; ++t) {
    readers.emplace_back([&] {
      auto policy = v1::Policy::NewStub(daemon.channel());
      for (int i = 0; i < 8; ++i) {
        grpc::ClientContext ctx;
        v1::ListEpisodesReply list;
        if (!policy->ListEpisodes(&ctx, {}, &list).ok()) ++failures;
        std::string jsonl;
        if (!Export(daemon.channel(), "jsonl", &jsonl).ok()) ++failures;
        uint64_t records = 0;
        if (!ConsecutiveRecords(jsonl, &records)) ++inconsistent;
        if (records > most_records.load()) most_records = records;
      }
    });
  }
  for (std::thread& r : readers) r.join();
  const int trips_while_reading = trips.load();
  reading = false;
  writer.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(inconsistent.load(), 0);
  EXPECT_GE(most_records.load(), 200u);  // the 100 frames and their actions at least
  EXPECT_GT(trips_while_reading, 0) << "the robot got no action while viewers read";
}

// An export holds a reader thread while its client takes the chunks; with two
// threads only one export runs at once, so a second is refused, counted, and
// its place comes back when the first ends.
TEST(StoreReadsTest, AnExportPastTheReaderThreadsIsRefusedAndCounted) {
  Daemon daemon(WithLimits("store_reader_threads = 2\n"));
  ASSERT_TRUE(daemon.ok());
  FakeRobot robot(daemon.channel());
  GoOnline(daemon);
  // Enough log that the export cannot all sit in gRPC's windows and the
  // export's queued chunks while its client reads nothing.
  for (int i = 0; i < 3000; ++i) ASSERT_TRUE(RoundTrip(robot, i));

  auto control = v1::Control::NewStub(daemon.channel());
  auto held_ctx = std::make_unique<grpc::ClientContext>();
  v1::ExportRequest req;
  req.set_format("jsonl");
  auto held = control->Export(held_ctx.get(), req);
  v1::ExportChunk first;
  ASSERT_TRUE(held->Read(&first)) << "the held export sent nothing";

  std::string data;
  const grpc::Status refused = Export(daemon.channel(), "jsonl", &data);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
      << refused.error_message();
  EXPECT_THAT(refused.error_message(), ::testing::HasSubstr("exports run already"));
  EXPECT_EQ(MetricValue(daemon, "aibo_refused_store_reads_total"), 1);
  // Short reads still get the other thread.
  grpc::ClientContext list_ctx;
  v1::ListEpisodesReply list;
  EXPECT_TRUE(
      v1::Policy::NewStub(daemon.channel())->ListEpisodes(&list_ctx, {}, &list).ok());

  held_ctx->TryCancel();
  held->Finish();
  held.reset();
  grpc::Status again;
  for (int i = 0; i < 100; ++i) {
    again = Export(daemon.channel(), "jsonl", &data);
    if (again.ok()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(again.ok()) << again.error_message();
  uint64_t records = 0;
  EXPECT_TRUE(ConsecutiveRecords(data, &records));
  EXPECT_GE(records, 3000u);  // a record for each frame at least
}

}  // namespace
}  // namespace aibo::testing
