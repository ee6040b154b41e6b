// The channel long-lived clients keep to aibod, against a real gRPC server on
// loopback that goes away and comes back on the same port.
#include "clients/common/aibod_channel.h"

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"

namespace aibo::clients {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

// A server whose Control answers UNIMPLEMENTED: enough for a channel to
// become READY.
std::unique_ptr<grpc::Server> Serve(int* port) {
  static v1::Control::Service control;
  grpc::ServerBuilder builder;
  builder.RegisterService(&control);
  builder.AddListeningPort("127.0.0.1:" + std::to_string(*port),
                           grpc::InsecureServerCredentials(), port);
  return builder.BuildAndStart();
}

// A port nothing listens on now (a server had it a moment ago).
int FreedPort() {
  int port = 0;
  auto server = Serve(&port);
  if (server == nullptr) return 0;
  server->Shutdown();
  return port;
}

// Fails the channel's first connect, so it is in its reconnect backoff.
void FailFirstConnect(grpc::Channel& channel) {
  channel.GetState(true);
  channel.WaitForConnected(std::chrono::system_clock::now() + milliseconds(500));
}

TEST(AibodChannelTest, TheRetryFindsTheChannelReadyWhenTheServerCameBackDuringTheWait) {
  int port = FreedPort();
  ASSERT_GT(port, 0);
  auto channel = MakeAibodChannel(Connection("127.0.0.1:" + std::to_string(port)),
                                  milliseconds(100), milliseconds(500));
  FailFirstConnect(*channel);
  EXPECT_NE(channel->GetState(false), GRPC_CHANNEL_READY);
  const int wanted = port;
  auto server = Serve(&port);
  ASSERT_NE(server, nullptr);
  ASSERT_EQ(port, wanted);
  EXPECT_TRUE(WaitToRetry(*channel, milliseconds(2000), {}));
  EXPECT_EQ(channel->GetState(false), GRPC_CHANNEL_READY);
  server->Shutdown();
}

TEST(AibodChannelTest, WaitsTheWholeTimeWhetherOrNotTheChannelIsReady) {
  int port = 0;
  auto server = Serve(&port);
  ASSERT_NE(server, nullptr);
  auto up = MakeAibodChannel(Connection("127.0.0.1:" + std::to_string(port)),
                             milliseconds(100), milliseconds(500));
  ASSERT_TRUE(
      up->WaitForConnected(std::chrono::system_clock::now() + milliseconds(5000)));
  // A ready channel does not cut the wait short: a call aibod refused is not
  // retried at once.
  auto start = Clock::now();
  EXPECT_TRUE(WaitToRetry(*up, milliseconds(300), {}));
  EXPECT_GE(Clock::now() - start, milliseconds(300));
  server->Shutdown();

  auto down = MakeAibodChannel(Connection("127.0.0.1:" + std::to_string(FreedPort())),
                               milliseconds(100), milliseconds(500));
  start = Clock::now();
  EXPECT_TRUE(WaitToRetry(*down, milliseconds(300), {}));
  EXPECT_GE(Clock::now() - start, milliseconds(300));
}

TEST(AibodChannelTest, StopsWaitingWhenAskedTo) {
  auto down = MakeAibodChannel(Connection("127.0.0.1:" + std::to_string(FreedPort())),
                               milliseconds(100), milliseconds(500));
  std::atomic<bool> stop{false};
  std::thread stopper([&] {
    std::this_thread::sleep_for(milliseconds(200));
    stop = true;
  });
  const auto start = Clock::now();
  EXPECT_FALSE(WaitToRetry(*down, std::chrono::seconds(60), [&] { return stop.load(); }));
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(30));
  stopper.join();
}

// A Control whose GetStatus answers the scripted codes in turn, then OK.
class ScriptedControl final : public v1::Control::Service {
 public:
  explicit ScriptedControl(std::vector<grpc::StatusCode> script)
      : script_(std::move(script)) {}
  grpc::Status GetStatus(grpc::ServerContext*, const v1::GetStatusRequest*,
                         v1::StatusReply* reply) override {
    const size_t i = calls_++;
    if (i < script_.size())
      return grpc::Status(script_[i], "scripted answer " + std::to_string(i));
    reply->set_mode("idle");
    return grpc::Status::OK;
  }
  size_t calls() const { return calls_.load(); }

 private:
  const std::vector<grpc::StatusCode> script_;
  std::atomic<size_t> calls_{0};
};

class RetryWhileStartingTest : public ::testing::Test {
 protected:
  void Start(std::vector<grpc::StatusCode> script) {
    control_ = std::make_unique<ScriptedControl>(std::move(script));
    grpc::ServerBuilder builder;
    builder.RegisterService(control_.get());
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    server_ = builder.BuildAndStart();
    ASSERT_NE(server_, nullptr);
    stub_ = v1::Control::NewStub(
        MakeAibodChannel(Connection("127.0.0.1:" + std::to_string(port)),
                         milliseconds(100), milliseconds(500)));
  }
  void TearDown() override {
    if (server_ != nullptr) server_->Shutdown();
  }
  grpc::Status Call() {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    v1::StatusReply st;
    grpc::Status s = stub_->GetStatus(&ctx, {}, &st);
    if (s.ok()) mode_ = st.mode();
    return s;
  }

  std::unique_ptr<ScriptedControl> control_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::Control::Stub> stub_;
  std::string mode_;
};

TEST_F(RetryWhileStartingTest, RetriesWhatAStartingAibodAnswersUntilItServes) {
  // UNAVAILABLE while the learner is built, CANCELLED at the start-up
  // server's hand-over, DEADLINE_EXCEEDED on a loaded machine.
  Start({grpc::StatusCode::UNAVAILABLE, grpc::StatusCode::CANCELLED,
         grpc::StatusCode::DEADLINE_EXCEEDED, grpc::StatusCode::UNAVAILABLE});
  const grpc::Status s = RetryWhileStarting(
      [this] { return Call(); }, std::chrono::seconds(30), milliseconds(10), {});
  EXPECT_TRUE(s.ok()) << s.error_code() << " " << s.error_message();
  EXPECT_EQ(control_->calls(), 5u);
  EXPECT_EQ(mode_, "idle");
}

TEST_F(RetryWhileStartingTest, AnyOtherAnswerIsReturnedAtOnce) {
  Start({grpc::StatusCode::UNAVAILABLE, grpc::StatusCode::PERMISSION_DENIED});
  const grpc::Status s = RetryWhileStarting(
      [this] { return Call(); }, std::chrono::seconds(30), milliseconds(10), {});
  EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(s.error_message(), "scripted answer 1");
  EXPECT_EQ(control_->calls(), 2u);
}

TEST_F(RetryWhileStartingTest, GivesUpAfterTheTimeoutNamingTheWaitAndTheLastAnswer) {
  Start(std::vector<grpc::StatusCode>(1000, grpc::StatusCode::UNAVAILABLE));
  const auto start = Clock::now();
  const grpc::Status s = RetryWhileStarting([this] { return Call(); }, milliseconds(300),
                                            milliseconds(20), {});
  EXPECT_GE(Clock::now() - start, milliseconds(250));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_NE(s.error_message().find("did not serve within 300 ms"), std::string::npos)
      << s.error_message();
  EXPECT_NE(s.error_message().find("scripted answer"), std::string::npos)
      << s.error_message();
  EXPECT_GE(control_->calls(), 2u);
}

TEST_F(RetryWhileStartingTest, StopsWhenAskedTo) {
  Start(std::vector<grpc::StatusCode>(1000, grpc::StatusCode::UNAVAILABLE));
  std::atomic<int> tries{0};
  const grpc::Status s = RetryWhileStarting(
      [&] {
        ++tries;
        return Call();
      },
      std::chrono::seconds(60), milliseconds(10), [&] { return tries.load() >= 3; });
  EXPECT_EQ(s.error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_EQ(s.error_message(), "stopped while waiting for aibod");
  EXPECT_EQ(tries.load(), 3);
}

}  // namespace
}  // namespace aibo::clients
