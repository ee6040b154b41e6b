// aibod's start-up and shutdown as grpc.health.v1 reports them: the port is
// bound before a large store is recovered, health says NOT_SERVING and the
// aibo.v1 services answer UNAVAILABLE until the learner is back, then SERVING;
// at SIGTERM health turns NOT_SERVING before the process exits.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "clients/common/aibod_channel.h"
#include "server/daemon_config.h"
#include "learning/learner.h"
#include "storage/recorder.h"
#include "storage/sqlite_store.h"
#include "tests/integration/daemon_harness.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using ::testing::HasSubstr;

// Steps recorded straight into <state_dir>/aibod.db (two records each: the
// frame and the policy's action), without a snapshot after them, so that
// aibod replays them all when it starts. Returns the records written.
uint64_t RecordSteps(const std::string& state_dir, const learning::LearnerConfig& config,
                     int steps) {
  storage::StoreOptions so;
  so.durable = false;  // a test fixture; aibod's own writes stay durable
  so.check_integrity = false;
  auto store = storage::SqliteStore::Open(state_dir + "/aibod.db", config, so);
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  if (!store.ok()) return 0;
  storage::RecorderOptions ro;
  ro.writer.snapshot_every = 1u << 30;  // no automatic snapshot
  auto recorder = storage::Recorder::Create(store->get(), {}, ro);
  EXPECT_TRUE(recorder.ok()) << recorder.status().ToString();
  if (!recorder.ok()) return 0;
  for (int i = 0; i < steps; ++i) {
    const std::vector<double> raw = {static_cast<double>(i % 2),
                                     static_cast<double>(150 + (i * 37) % 700)};
    auto observed = (*recorder)->Observe(raw);
    EXPECT_TRUE(observed.ok()) << observed.status().ToString();
    if (!observed.ok()) return 0;
    auto chosen = (*recorder)->Choose();
    EXPECT_TRUE(chosen.ok()) << chosen.status().ToString();
    if (!chosen.ok()) return 0;
    if (i % 50 == 49) {
      EXPECT_TRUE((*recorder)->EndEpisode(learning::Outcome::kNone).ok());
    }
  }
  EXPECT_TRUE((*store)->Flush().ok());
  return (*store)->committed_seq();
}

TEST(DaemonStartupTest, HealthIsNotServingWhileALargeStoreIsRecovered) {
  TempDir dir("aibod-startup");
  const std::string state = dir.Path("state");

  // A first aibod creates the store under the harness's learner config.
  learning::LearnerConfig learner;
  {
    Daemon first([&] {
      DaemonOptions o;
      o.state_dir = state;
      return o;
    }());
    ASSERT_TRUE(first.ok());
    server::DaemonConfig config = server::DefaultDaemonConfig();
    ASSERT_TRUE(server::LoadDaemonConfigFile(first.config_path(), &config).ok());
    learner = config.learner;
    ASSERT_EQ(first.Stop(), 0);
  }
  // A million records take about a second to replay here, well past the 250 ms
  // after which aibod listens before its brain exists (300,000 came close to it
  // on a quiet machine).
  const uint64_t records = RecordSteps(state, learner, 500000);
  ASSERT_GE(records, 1000000u);

  DaemonOptions o;
  o.state_dir = state;
  o.wait_until_serving = false;
  Daemon daemon(o);
  ASSERT_TRUE(daemon.ok()) << "no port file";

  // A client that starts with aibod waits through the start-up and the
  // hand-over and gets its answer. Calling every 2 ms, it meets a call the
  // hand-over CANCELLED in about half the runs here.
  grpc::Status waited;
  std::jthread waiter([&] {
    auto stub = v1::Control::NewStub(daemon.channel());
    waited = clients::RetryWhileStarting(
        [&] {
          grpc::ClientContext ctx;
          ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
          v1::StatusReply st;
          return stub->GetStatus(&ctx, {}, &st);
        },
        std::chrono::seconds(120), std::chrono::milliseconds(2), {});
  });

  // From the moment the port is bound: NOT_SERVING, services UNAVAILABLE
  // naming the start-up, then SERVING.
  int not_serving = 0, serving = 0, handover_failures = 0;
  std::string starting_message;
  auto control = v1::Control::NewStub(daemon.channel());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (serving == 0 && std::chrono::steady_clock::now() < deadline) {
    grpc::Status call;
    std::optional<Health> h = CheckHealth(daemon.channel(), &call);
    if (h == Health::kNotServing) {
      ++not_serving;
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
      v1::StatusReply st;
      grpc::Status s = control->GetStatus(&ctx, {}, &st);
      if (s.error_code() == grpc::StatusCode::UNAVAILABLE &&
          s.error_message().find("starting") != std::string::npos)
        starting_message = s.error_message();
    } else if (h == Health::kServing) {
      ++serving;
    } else {
      // The hand-over from the start-up server may fail a call in flight as
      // that server closes (UNAVAILABLE or CANCELLED; the client retries);
      // anything else is wrong.
      ASSERT_FALSE(h.has_value()) << "health " << static_cast<int>(*h);
      ASSERT_TRUE(call.error_code() == grpc::StatusCode::UNAVAILABLE ||
                  call.error_code() == grpc::StatusCode::CANCELLED)
          << call.error_code() << " " << call.error_message();
      ++handover_failures;
      ASSERT_TRUE(daemon.running()) << "aibod exited during start-up";
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_GE(not_serving, 1);
  EXPECT_LE(handover_failures, 3);
  ASSERT_EQ(serving, 1);
  EXPECT_THAT(starting_message, HasSubstr("aibod is starting"));
  waiter.join();
  EXPECT_TRUE(waited.ok()) << waited.error_code() << " " << waited.error_message();

  // Serving: the recovered learner answers.
  {
    grpc::ClientContext ctx;
    v1::StatusReply st;
    grpc::Status s = control->GetStatus(&ctx, {}, &st);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(st.store_health(), "ok");
    EXPECT_GE(st.table_states(), 1u);
  }

  // SIGTERM: a watcher hears NOT_SERVING before the stream ends.
  HealthWatch watch(daemon.channel());
  ASSERT_TRUE(watch.WaitFor(Health::kServing));
  daemon.Signal(SIGTERM);
  EXPECT_TRUE(watch.WaitFor(Health::kNotServing));
  EXPECT_TRUE(watch.ended.WaitFor([](const grpc::Status&) { return true; }));
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonStartupTest, AStoreThatCannotOpenLeavesNoPortFile) {
  // A state dir that is a file: the store cannot be created; aibod exits
  // refusing to start and leaves no port file behind.
  TempDir dir("aibod-startup");
  std::ofstream(dir.Path("state")) << "not a directory\n";
  const std::string port_file = dir.Path("port");
  EXPECT_EQ(Daemon::RunToExit({"--listen", "127.0.0.1:0", "--metrics-listen", "off",
                               "--port-file", port_file, "--state-dir", dir.Path("state"),
                               "--log-level", "off"}),
            2);
  EXPECT_FALSE(std::filesystem::exists(port_file));
}

}  // namespace
}  // namespace aibo::testing
