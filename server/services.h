// The aibo.v1 gRPC services: thin adapters that check the caller's token,
// post work to the brain's strand and answer from there.
//
// Thread-safety: the services are called by gRPC on its threads; they hold no
// state of their own beyond pointers to the brain, the event hub and the
// token checker, which must outlive the server.
#ifndef AIBO_SERVER_SERVICES_H_
#define AIBO_SERVER_SERVICES_H_

#include <grpcpp/impl/codegen/service_type.h>

#include <memory>
#include <vector>

namespace aibo::server {

class Brain;
class EventHub;
class TokenAuth;

struct ServiceDeps {
  Brain* brain = nullptr;
  EventHub* hub = nullptr;
  const TokenAuth* auth = nullptr;
};

// RobotLink, Teleop, Control, Policy and Events, ready to register.
std::vector<std::unique_ptr<grpc::Service>> MakeServices(const ServiceDeps& deps);

}  // namespace aibo::server

#endif  // AIBO_SERVER_SERVICES_H_
