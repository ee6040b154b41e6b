// RunDaemon: aibod's life from start-up to exit - the gRPC server (aibo.v1
// services, grpc.health.v1, reflection) on the TCP port and the Unix socket,
// the brain, /metrics, and signals.
//
// Start-up: the listeners are bound first (detail/grpc_listener.h; a port or
// socket another process holds stops aibod there, naming it). When building
// the brain takes longer than 250 ms (recovering a large store), a start-up
// server takes the listeners' connections first (port file written):
// grpc.health.v1 NOT_SERVING, aibo.v1 calls UNAVAILABLE "aibod is starting:
// ...". The running server then takes them over and health turns SERVING.
// Signals that arrive meanwhile are handled after.
// SIGTERM/SIGINT: health NOT_SERVING, stop accepting, finish the step, flush
// the store, write a snapshot, remove the socket file, return 0. SIGHUP: re-read the
// config file and apply the live-safe fields (see LiveChanges), logging which. Call once,
// from main, before any other thread is started.
#ifndef AIBO_SERVER_DAEMON_H_
#define AIBO_SERVER_DAEMON_H_

#include <functional>
#include <string>

#include "server/daemon_config.h"

namespace aibo::server {

// `apply_flags` re-applies the command line's overrides to a freshly read file
// on SIGHUP. Returns the process exit code: 0 after a clean shutdown, 2 when
// refused at start-up (bad config, security rules), 1 when the server cannot
// start.
int RunDaemon(const DaemonConfig& config, const std::string& config_path,
              const std::function<void(DaemonConfig*)>& apply_flags);

}  // namespace aibo::server

#endif  // AIBO_SERVER_DAEMON_H_
