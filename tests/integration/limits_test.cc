// What one peer can cost the real aibod: a client that stops reading, frames
// larger than a sensor frame needs, too many streams. Each test is a probe of
// issue #26's table at a smaller size, against the aibod binary on loopback;
// memory is aibod's VmRSS from /proc, with bounds far from what the probe took
// before the limits (tens of MB more than the limits allow).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <thread>

#include "tests/integration/daemon_harness.h"
#include "tests/rcode_bridge/proc_status.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using std::chrono::milliseconds;
using std::chrono::seconds;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

// No probe may raise aibod's memory by more than this (issue #26's target).
constexpr long kPerPeerBoundKib = 64 * 1024;

// aibod's resident memory, settled: the least of a few samples.
long SettledRssKib(pid_t pid) {
  long least = VmRssKib(pid);
  for (int i = 0; i < 5; ++i) {
    std::this_thread::sleep_for(milliseconds(100));
    least = std::min(least, VmRssKib(pid));
  }
  return least;
}

// A robot-role client that writes `frames` frames made by `frame` on its own
// thread and reads nothing until told.
class UnreadRobot {
 public:
  UnreadRobot(Daemon& daemon, int frames, std::function<v1::BridgeMessage(int)> frame)
      : stub_(v1::RobotLink::NewStub(daemon.channel())) {
    ctx_.set_deadline(std::chrono::system_clock::now() + seconds(120));
    stream_ = stub_->Connect(&ctx_);
    writer_ = std::thread([this, frames, frame = std::move(frame)] {
      for (int i = 0; i < frames; ++i) {
        if (!stream_->Write(frame(i))) break;
      }
      written_ = true;
    });
  }
  ~UnreadRobot() {
    ctx_.TryCancel();
    writer_.join();
  }
  bool written() const { return written_.load(); }
  // Reads whatever is queued and the final status.
  grpc::Status ReadToEnd() {
    v1::RobotCommand c;
    while (stream_->Read(&c)) {
    }
    return stream_->Finish();
  }

 private:
  std::unique_ptr<v1::RobotLink::Stub> stub_;
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::BridgeMessage, v1::RobotCommand>> stream_;
  std::atomic<bool> written_{false};
  std::thread writer_;
};

TEST(DaemonLimitsTest, ARobotClientThatStopsReadingIsDroppedAndItsMemoryReturns) {
  // 20,000 frames, each refused (a 2 kB value that is not a number, and no
  // Distance): 40 MB in, 20,000 rejections out for a client that reads none.
  Daemon daemon(WithLimits("stream_queue_messages = 64\nstream_queue_bytes = 65536\n"));
  ASSERT_TRUE(daemon.ok());
  const std::string text(2000, 'x');
  const long idle = SettledRssKib(daemon.pid());
  ASSERT_GT(idle, 0);
  long peak = idle;
  const std::string dropped = "aibo_dropped_streams_total{stream=\"robot_link\"}";
  {
    UnreadRobot robot(daemon, 20000, [&](int i) {
      v1::BridgeMessage m;
      m.mutable_frame()->set_seq(static_cast<uint64_t>(i));
      auto* b = m.mutable_frame()->add_values();
      b->set_name("Pink_Ball");
      b->set_unparsed(text);
      return m;
    });
    ASSERT_TRUE(WaitUntil(
        [&] {
          peak = std::max(peak, VmRssKib(daemon.pid()));
          return MetricValue(daemon, dropped) >= 1 || robot.written();
        },
        seconds(120)));
    // A last chance for a drop decided as the last frame went in.
    const bool was_dropped =
        WaitUntil([&] { return MetricValue(daemon, dropped) >= 1; }, seconds(5));
    peak = std::max(peak, VmRssKib(daemon.pid()));
    ASSERT_TRUE(was_dropped) << "a client that reads nothing was never dropped";
    // No status can reach it behind a write it never reads: it is cancelled.
    const grpc::Status end = robot.ReadToEnd();
    EXPECT_EQ(end.error_code(), grpc::StatusCode::CANCELLED) << end.error_message();
  }
  // And the robot link is free again for the next robot, at once.
  EXPECT_FALSE(StatusOf(v1::Control::NewStub(daemon.channel()).get()).robot_linked());
  // Gone with the peer: the same as idle, give or take the allocator's own.
  long after = 0;
  (void)WaitUntil(
      [&] {
        after = SettledRssKib(daemon.pid());
        return after <= idle + idle / 10 + 8 * 1024;
      },
      seconds(10));
  std::printf("unread robot: idle %ld KiB, peak %ld KiB, after %ld KiB\n", idle, peak,
              after);
  if (!kRssMeasuresOurCode) return;
  EXPECT_LT(peak - idle, kPerPeerBoundKib) << "idle " << idle << " KiB, peak " << peak;
  EXPECT_LE(after, idle + idle / 10 + 8 * 1024) << "idle " << idle << " KiB";
}

// An Events subscriber that reads nothing until told.
class UnreadSubscriber {
 public:
  explicit UnreadSubscriber(Daemon& daemon)
      : stub_(v1::Events::NewStub(daemon.channel())) {
    ctx_.set_deadline(std::chrono::system_clock::now() + seconds(120));
    reader_ = stub_->Subscribe(&ctx_, v1::SubscribeRequest());
    reader_->WaitForInitialMetadata();  // subscribed from here on
  }
  ~UnreadSubscriber() { ctx_.TryCancel(); }
  grpc::Status ReadToEnd() {
    v1::Event e;
    while (reader_->Read(&e)) {
    }
    return reader_->Finish();
  }

 private:
  std::unique_ptr<v1::Events::Stub> stub_;
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReader<v1::Event>> reader_;
};

TEST(DaemonLimitsTest, AnEventsSubscriberThatStopsReadingIsBoundedByBytesThenDropped) {
  // Frames of 60 kB (a value that is not a number): each is an event. With
  // the count bound alone, 1,024 of them (60 MB) would wait for a dashboard
  // that reads nothing.
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  const long idle = SettledRssKib(daemon.pid());
  long peak = idle;
  UnreadSubscriber dashboard(daemon);
  FakeRobot robot(daemon.channel());
  const std::string text(60000, 'x');
  const std::string dropped = "aibo_dropped_streams_total{stream=\"events\"}";
  bool ended = false;
  for (int round = 0; round < 30 && !ended; ++round) {
    for (int i = 0; i < 100; ++i) {
      v1::BridgeMessage m;
      m.mutable_frame()->set_seq(static_cast<uint64_t>(round * 100 + i));
      auto* b = m.mutable_frame()->add_values();
      b->set_name("Pink_Ball");
      b->set_unparsed(text);
      robot.Send(m);
    }
    ended = WaitUntil(
        [&] {
          peak = std::max(peak, VmRssKib(daemon.pid()));
          return MetricValue(daemon, dropped) >= 1;
        },
        milliseconds(250));
  }
  std::printf("unread subscriber: idle %ld KiB, peak %ld KiB\n", idle, peak);
  ASSERT_TRUE(ended) << "the subscriber was never dropped";
  // RESOURCE_EXHAUSTED naming why when no write was in flight; CANCELLED
  // when one was (it would never have completed).
  const grpc::Status end = dashboard.ReadToEnd();
  EXPECT_TRUE(end.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED ||
              end.error_code() == grpc::StatusCode::CANCELLED)
      << end.error_code() << " " << end.error_message();
  EXPECT_EQ(MetricValue(daemon, "aibo_event_subscribers"), 0);
  // 1 MiB of events queued, and what the connection's window holds.
  if (kRssMeasuresOurCode) {
    EXPECT_LT(peak - idle, 32 * 1024) << "idle " << idle;
  }
}

v1::BridgeMessage FrameWithText(uint64_t seq, size_t bytes) {
  v1::BridgeMessage m;
  m.mutable_frame()->set_seq(seq);
  auto* b = m.mutable_frame()->add_values();
  b->set_name("Pink_Ball");
  b->set_unparsed(std::string(bytes, 'x'));
  return m;
}

TEST(DaemonLimitsTest, AFrameOverMaxFrameBytesIsRefusedBeforeItIsPublished) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  auto control = v1::Control::NewStub(daemon.channel());
  FakeDashboard dash(daemon.channel());
  FakeRobot robot(daemon.channel());
  robot.Send(FrameWithText(7, 100 * 1000));
  auto refused = robot.Next([](const v1::RobotCommand& c) { return c.has_rejection(); });
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->rejection().frame_seq(), 7u);
  EXPECT_EQ(refused->rejection().code(), static_cast<int>(grpc::RESOURCE_EXHAUSTED));
  EXPECT_THAT(refused->rejection().message(),
              HasSubstr("limits.max_frame_bytes (65536)"));
  // The link stays up, and the next frame is taken; the dashboard never saw
  // the refused one.
  robot.Frame(0, 500, 8);
  auto seen = dash.Next([](const v1::Event& e) {
    return e.has_frame() && (e.frame().seq() == 7 || e.frame().seq() == 8);
  });
  ASSERT_TRUE(seen);
  EXPECT_EQ(seen->frame().seq(), 8u);
  EXPECT_TRUE(StatusOf(control.get()).robot_linked());
  EXPECT_GE(MetricValue(daemon, "aibo_rejected_frames_total"), 1);
}

TEST(DaemonLimitsTest, AMessageOverMaxMessageBytesEndsItsCallWithResourceExhausted) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  // Its own call, with a deadline: gRPC refuses the message before aibod's
  // code sees it and ends the call, so the client's write and reads end.
  auto stub = v1::RobotLink::NewStub(daemon.channel());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + seconds(30));
  auto stream = stub->Connect(&ctx);
  (void)stream->Write(FrameWithText(1, 2 << 20));  // false once the call has ended
  v1::RobotCommand c;
  while (stream->Read(&c)) {
  }
  const grpc::Status end = stream->Finish();
  EXPECT_EQ(end.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
      << end.error_message();
  // aibod serves on, and the link is free for the next robot.
  EXPECT_TRUE(WaitUntil(
      [&] {
        return !StatusOf(v1::Control::NewStub(daemon.channel()).get()).robot_linked();
      },
      seconds(10)));
}

TEST(DaemonLimitsTest, StreamsPerPeerAreLimitedAndTheirPlacesComeBack) {
  Daemon daemon(WithLimits("max_streams_per_peer = 3\n"));
  ASSERT_TRUE(daemon.ok());
  auto first = std::make_unique<UnreadSubscriber>(daemon);
  UnreadSubscriber second(daemon), third(daemon);
  {
    UnreadSubscriber fourth(daemon);
    const grpc::Status refused = fourth.ReadToEnd();
    EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_THAT(refused.error_message(), HasSubstr("limits.max_streams_per_peer"));
  }
  // A robot link counts too: the same address.
  {
    FakeRobot robot(daemon.channel());
    const grpc::Status refused = robot.WaitFinish();
    EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  }
  EXPECT_GE(MetricValue(daemon, "aibo_refused_streams_total"), 2);
  first.reset();  // its place is given back once the call has ended
  ASSERT_TRUE(WaitUntil(
      [&] { return MetricValue(daemon, "aibo_event_subscribers") == 2; }, seconds(10)));
  FakeDashboard again(daemon.channel());
  EXPECT_TRUE(WaitUntil(
      [&] { return MetricValue(daemon, "aibo_event_subscribers") == 3; }, seconds(10)));
}

TEST(DaemonLimitsTest, ARobotClientFrozenWithSigstopLosesTheLinkWithinSeconds) {
  Daemon daemon(WithLimits("keepalive_time_ms = 500\nkeepalive_timeout_ms = 1000\n"));
  ASSERT_TRUE(daemon.ok());
  auto control = v1::Control::NewStub(daemon.channel());
  // The frozen client is a real process: aibo-sim's robot behind rcode-bridge.
  ChildOptions so;
  so.args = {"--port",  "0",   "--control-listen", "127.0.0.1:0",
             "--speed", "max", "--seed",           "1"};
  so.stdout_to = ChildOptions::Stdout::kPipe;
  auto sim = ChildProcess::Start(AIBO_SIM_BIN, std::move(so));
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  StatusOr<std::string> line = (*sim)->ReadLine(seconds(20));
  ASSERT_TRUE(line.ok() && line->find("listening on") != std::string::npos);
  ChildOptions bo;
  bo.args = {"--robot",      line->substr(line->rfind(' ') + 1),
             "--aibod",      daemon.address(),
             "--actions",    AIBO_ACTIONS_TOML,
             "--frame-rate", "20"};
  auto bridge = ChildProcess::Start(RCODE_BRIDGE_BIN, std::move(bo));
  ASSERT_TRUE(bridge.ok()) << bridge.status().ToString();
  ASSERT_TRUE(
      WaitUntil([&] { return StatusOf(control.get()).robot_linked(); }, seconds(30)));

  (*bridge)->Signal(SIGSTOP);
  const auto frozen = Clock::now();
  const bool freed =
      WaitUntil([&] { return !StatusOf(control.get()).robot_linked(); }, seconds(30));
  const double took = std::chrono::duration<double>(Clock::now() - frozen).count();
  (*bridge)->Signal(SIGCONT);
  EXPECT_TRUE(freed) << "a frozen client still held the robot link after 30 s";
  std::printf("frozen robot client: link freed after %.2f s\n", took);
  (*bridge)->Stop(milliseconds(2000));
  (*sim)->Stop(milliseconds(2000));
}

}  // namespace
}  // namespace aibo::testing
