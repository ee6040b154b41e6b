#include "rcode_bridge/sim/sim_world_server.h"

#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

#include <charconv>
#include <chrono>
#include <utility>

#include "rcode_bridge/sim/sim_world_service.h"

namespace aibo::sim {

namespace {

// "127.a.b.c" with every part a decimal 0..255.
bool IsIpv4Loopback(std::string_view host) {
  int parts = 0;
  int first = -1;
  while (true) {
    const size_t dot = host.find('.');
    const std::string_view part = host.substr(0, dot);
    int value = -1;
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), value);
    if (part.empty() || part.size() > 3 || ec != std::errc() ||
        end != part.data() + part.size() || value > 255) {
      return false;
    }
    if (parts == 0) first = value;
    ++parts;
    if (dot == std::string_view::npos) break;
    host.remove_prefix(dot + 1);
  }
  return parts == 4 && first == 127;
}

}  // namespace

StatusOr<ControlListen> ParseControlListen(std::string_view text) {
  const size_t colon = text.rfind(':');
  if (colon == std::string_view::npos || colon == 0) {
    return InvalidArgumentError("control listen address '" + std::string(text) +
                                "' is not HOST:PORT");
  }
  const std::string_view host = text.substr(0, colon);
  const std::string_view port_text = text.substr(colon + 1);
  int port = -1;
  const auto [end, ec] =
      std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (port_text.empty() || ec != std::errc() ||
      end != port_text.data() + port_text.size() || port < 0 || port > 65535) {
    return InvalidArgumentError("control listen address '" + std::string(text) +
                                "': port must be 0..65535");
  }
  if (host != "localhost" && host != "[::1]" && !IsIpv4Loopback(host)) {
    return PermissionDeniedError(
        "control listen address '" + std::string(text) +
        "' is not loopback; the control interface has no authentication, so only "
        "127.0.0.1, localhost or [::1] are allowed");
  }
  return ControlListen{std::string(host), static_cast<uint16_t>(port)};
}

StatusOr<std::unique_ptr<SimWorldServer>> SimWorldServer::Start(
    SimControl* control, const ControlListen& listen) {
  grpc::EnableDefaultHealthCheckService(true);
  auto service = std::make_unique<SimWorldService>(control);
  grpc::ServerBuilder builder;
  int selected_port = 0;
  builder.AddListeningPort(listen.ToString(), grpc::InsecureServerCredentials(),
                           &selected_port);
  builder.RegisterService(service.get());
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || selected_port <= 0 || selected_port > 65535) {
    return UnavailableError("cannot serve SimWorld on " + listen.ToString());
  }
  return std::unique_ptr<SimWorldServer>(
      new SimWorldServer(listen.host, static_cast<uint16_t>(selected_port),
                         std::move(service), std::move(server)));
}

SimWorldServer::SimWorldServer(std::string host, uint16_t port,
                               std::unique_ptr<SimWorldService> service,
                               std::unique_ptr<grpc::Server> server)
    : host_(std::move(host)),
      port_(port),
      service_(std::move(service)),
      server_(std::move(server)) {}

SimWorldServer::~SimWorldServer() { Stop(); }

std::string SimWorldServer::address() const {
  return host_ + ":" + std::to_string(port_);
}

void SimWorldServer::Stop() {
  if (server_ == nullptr) return;
  server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  server_->Wait();
  server_.reset();
}

}  // namespace aibo::sim
