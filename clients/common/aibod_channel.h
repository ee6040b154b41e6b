// The gRPC channel a long-lived client of aibod keeps (the bridge, the
// dashboard, the joystick), and the wait that lets it reconnect promptly.
//
// gRPC reconnects a channel on its own schedule: after a failed connect it
// waits 1 s, then 1.6 times longer each time, up to 2 min. A client that
// retries every second still finds the channel failing for tens of seconds
// after a long aibod outage. MakeAibodChannel holds gRPC's backoff to the
// client's own. And with no call in flight, gRPC notices that a connect has
// completed only on its 5 s backup poll, after a short connect attempt has
// timed out; a client waiting between retries waits on the channel
// (WaitToRetry), which polls the connection attempt, instead of sleeping.
//
// Thread-safe as grpc::Channel is.
#ifndef AIBO_CLIENTS_COMMON_AIBOD_CHANNEL_H_
#define AIBO_CLIENTS_COMMON_AIBOD_CHANNEL_H_

#include <grpcpp/channel.h>
#include <grpcpp/support/channel_arguments.h>
#include <grpcpp/support/status.h>

#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "clients/common/connection.h"

namespace aibo::clients {

// A channel of `connection` (connection.h: its address and credentials) whose
// reconnect backoff starts at `initial_backoff` and grows to at most
// `max_backoff` (gRPC keeps at least 100 ms). `args` may carry other channel
// arguments.
std::shared_ptr<grpc::Channel> MakeAibodChannel(const Connection& connection,
                                                std::chrono::milliseconds initial_backoff,
                                                std::chrono::milliseconds max_backoff,
                                                grpc::ChannelArguments args = {});

// Waits `wait` before the client tries aibod again, and meanwhile waits on
// the channel whenever it is not READY, so a reconnection completes and the
// next try finds it READY if aibod is back. Checks `stopping` (may be empty)
// at least every 100 ms; false once it says true, else true after `wait`.
bool WaitToRetry(grpc::Channel& channel, std::chrono::steady_clock::duration wait,
                 const std::function<bool()>& stopping);

// Makes `call` (one unary call to aibod, with its own deadline) until aibod
// serves it, for a client that starts with aibod. While aibod builds its
// learner it answers UNAVAILABLE (kAibodStarting, common/startup.h); a call that
// reaches its start-up server as that server hands the port to the running
// one comes back CANCELLED (gRPC cancels a call not yet given to a handler
// when its server shuts down), and one on a loaded machine DEADLINE_EXCEEDED.
// Those three are tried again every `interval` until `timeout` has passed,
// then the last of them is returned with the wait named in its message. Any
// other status, OK included, is returned at once. Checks `stopping` (may be
// empty) before every try; CANCELLED "stopped while waiting for aibod" once
// it says true.
grpc::Status RetryWhileStarting(const std::function<grpc::Status()>& call,
                                std::chrono::steady_clock::duration timeout,
                                std::chrono::steady_clock::duration interval,
                                const std::function<bool()>& stopping);

}  // namespace aibo::clients

#endif  // AIBO_CLIENTS_COMMON_AIBOD_CHANNEL_H_
