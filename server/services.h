// The aibo.v1 gRPC services: thin adapters that check the caller's token,
// post work to the brain's strand and answer from there.
//
// Thread-safety: the services are called by gRPC on its threads; they hold no
// state of their own beyond pointers to the brain, the event hub, the token
// checker and the metrics, which must outlive the server.
//
// Limits ([limits] in deploy/aibod.toml documents each): a RobotLink or Teleop
// client that leaves more than limits.stream_queue_messages replies (or
// stream_queue_bytes) unread is dropped: its call is cancelled, it loses the
// robot link or the lease at once, and aibo_dropped_streams_total counts it.
// A RobotLink message over limits.max_frame_bytes is refused with a
// RESOURCE_EXHAUSTED Rejection before the brain sees it. RobotLink, Teleop and
// Events streams beyond limits.max_streams_per_peer (per client address) or
// limits.max_streams are refused with RESOURCE_EXHAUSTED naming the limit.
#ifndef AIBO_SERVER_SERVICES_H_
#define AIBO_SERVER_SERVICES_H_

#include <grpcpp/impl/codegen/service_type.h>

#include <memory>
#include <vector>

#include "server/daemon_config.h"

namespace aibo::server {

class Brain;
class EventHub;
class TokenAuth;
struct Metrics;

struct ServiceDeps {
  Brain* brain = nullptr;
  EventHub* hub = nullptr;
  const TokenAuth* auth = nullptr;
  Metrics* metrics = nullptr;  // null: nothing counted
  LimitsConfig limits;
};

// RobotLink, Teleop, Control, Policy and Events, ready to register.
std::vector<std::unique_ptr<grpc::Service>> MakeServices(const ServiceDeps& deps);

}  // namespace aibo::server

#endif  // AIBO_SERVER_SERVICES_H_
