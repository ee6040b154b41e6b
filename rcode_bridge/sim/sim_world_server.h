// SimWorldServer: runs the SimWorld gRPC control service (sim_world_service.h)
// and the standard grpc.health.v1 health service on a loopback address.
//
// The control interface has no authentication: anyone who reaches it can move
// the ball and praise the robot. So it binds loopback only; ParseControlListen
// refuses every other address.
//
// This header keeps gRPC and the generated code out of its includers (main.cc).
//
// Thread-safety: Start and Stop from one thread; port() is const.
#ifndef AIBO_RCODE_BRIDGE_SIM_SIM_WORLD_SERVER_H_
#define AIBO_RCODE_BRIDGE_SIM_SIM_WORLD_SERVER_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "common/status.h"
#include "rcode_bridge/sim/sim_control.h"

namespace grpc {
class Server;
}  // namespace grpc

namespace aibo::sim {

class SimWorldService;

// A loopback listen address from "HOST:PORT": HOST one of 127.0.0.1 (any
// 127.x.y.z), localhost or [::1]; PORT 0..65535 (0 picks a free one).
struct ControlListen {
  std::string host;  // as given, e.g. "127.0.0.1" or "[::1]"
  uint16_t port = 0;
  std::string ToString() const { return host + ":" + std::to_string(port); }
};
// Errors: INVALID_ARGUMENT for a malformed address, PERMISSION_DENIED for a
// non-loopback host.
StatusOr<ControlListen> ParseControlListen(std::string_view text);

class SimWorldServer {
 public:
  // Starts serving control (not owned, must outlive the server) on listen.
  // Errors: UNAVAILABLE when the address cannot be bound.
  static StatusOr<std::unique_ptr<SimWorldServer>> Start(SimControl* control,
                                                         const ControlListen& listen);

  ~SimWorldServer();  // Stop()
  SimWorldServer(const SimWorldServer&) = delete;
  SimWorldServer& operator=(const SimWorldServer&) = delete;

  // The bound port (the chosen one when listen.port was 0).
  uint16_t port() const { return port_; }
  // "HOST:PORT" with the bound port, e.g. "127.0.0.1:40123".
  std::string address() const;

  // Stops accepting calls and waits (up to a second) for running ones.
  // Idempotent.
  void Stop();

 private:
  SimWorldServer(std::string host, uint16_t port,
                 std::unique_ptr<SimWorldService> service,
                 std::unique_ptr<grpc::Server> server);

  const std::string host_;
  const uint16_t port_;
  std::unique_ptr<SimWorldService> service_;
  std::unique_ptr<grpc::Server> server_;
};

}  // namespace aibo::sim

#endif  // AIBO_RCODE_BRIDGE_SIM_SIM_WORLD_SERVER_H_
