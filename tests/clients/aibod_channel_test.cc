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
  auto channel = MakeAibodChannel("127.0.0.1:" + std::to_string(port), milliseconds(100),
                                  milliseconds(500));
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
  auto up = MakeAibodChannel("127.0.0.1:" + std::to_string(port), milliseconds(100),
                             milliseconds(500));
  ASSERT_TRUE(
      up->WaitForConnected(std::chrono::system_clock::now() + milliseconds(5000)));
  // A ready channel does not cut the wait short: a call aibod refused is not
  // retried at once.
  auto start = Clock::now();
  EXPECT_TRUE(WaitToRetry(*up, milliseconds(300), {}));
  EXPECT_GE(Clock::now() - start, milliseconds(300));
  server->Shutdown();

  auto down = MakeAibodChannel("127.0.0.1:" + std::to_string(FreedPort()),
                               milliseconds(100), milliseconds(500));
  start = Clock::now();
  EXPECT_TRUE(WaitToRetry(*down, milliseconds(300), {}));
  EXPECT_GE(Clock::now() - start, milliseconds(300));
}

TEST(AibodChannelTest, StopsWaitingWhenAskedTo) {
  auto down = MakeAibodChannel("127.0.0.1:" + std::to_string(FreedPort()),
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

}  // namespace
}  // namespace aibo::clients
