// RunDaemon: aibod's life from start-up to exit - the gRPC server (aibo.v1
// services, grpc.health.v1, reflection), the brain, /metrics, and signals.
//
// Start-up: when building the brain takes longer than 250 ms (recovering a
// large store), a start-up server listens first on the same port (port file
// written): grpc.health.v1 NOT_SERVING, aibo.v1 calls UNAVAILABLE "aibod is
// starting: ...". The running server then takes the port over (SO_REUSEPORT)
// and health turns SERVING. Signals that arrive meanwhile are handled after.
// SIGTERM/SIGINT: health NOT_SERVING, stop accepting, finish the step, flush
// the store, write a snapshot, return 0. SIGHUP: re-read the config file and
// apply the live-safe fields (see LiveChanges), logging which.
// Call once, from main, before any other thread is started.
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
