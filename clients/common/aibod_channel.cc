#include "clients/common/aibod_channel.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <thread>
#include <utility>

namespace aibo::clients {

namespace {

int Ms(std::chrono::milliseconds d) {
  return static_cast<int>(
      std::clamp<int64_t>(d.count(), 0, std::numeric_limits<int>::max()));
}

}  // namespace

std::shared_ptr<grpc::Channel> MakeAibodChannel(const Connection& connection,
                                                std::chrono::milliseconds initial_backoff,
                                                std::chrono::milliseconds max_backoff,
                                                grpc::ChannelArguments args) {
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS,
              Ms(std::min(initial_backoff, max_backoff)));
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, Ms(max_backoff));
  return connection.NewChannel(std::move(args));
}

bool WaitToRetry(grpc::Channel& channel, std::chrono::steady_clock::duration wait,
                 const std::function<bool()>& stopping) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point end = Clock::now() + wait;
  for (;;) {
    if (stopping && stopping()) return false;
    const Clock::time_point now = Clock::now();
    if (now >= end) return true;
    const Clock::duration slice =
        std::min<Clock::duration>(end - now, std::chrono::milliseconds(100));
    if (channel.GetState(/*try_to_connect=*/true) == GRPC_CHANNEL_READY) {
      std::this_thread::sleep_for(slice);
    } else {
      // Returns early once connected; the loop then sleeps out the rest.
      channel.WaitForConnected(std::chrono::system_clock::now() + slice);
    }
  }
}

grpc::Status RetryWhileStarting(const std::function<grpc::Status()>& call,
                                std::chrono::steady_clock::duration timeout,
                                std::chrono::steady_clock::duration interval,
                                const std::function<bool()>& stopping) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point end = Clock::now() + timeout;
  for (;;) {
    if (stopping && stopping()) {
      return grpc::Status(grpc::StatusCode::CANCELLED, "stopped while waiting for aibod");
    }
    const grpc::Status s = call();
    const grpc::StatusCode code = s.error_code();
    if (code != grpc::StatusCode::UNAVAILABLE && code != grpc::StatusCode::CANCELLED &&
        code != grpc::StatusCode::DEADLINE_EXCEEDED) {
      return s;
    }
    if (Clock::now() + interval >= end) {
      const auto waited =
          std::chrono::duration_cast<std::chrono::milliseconds>(timeout).count();
      return grpc::Status(code, "aibod did not serve within " + std::to_string(waited) +
                                    " ms (last answer: " + s.error_message() + ")");
    }
    std::this_thread::sleep_for(interval);
  }
}

}  // namespace aibo::clients
