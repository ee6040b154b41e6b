#include "server/detail/grpc_listener.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include "server/detail/listen_address.h"
#include "server/detail/local_socket.h"

namespace aibo::server::detail {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using local = asio::local::stream_protocol;

GrpcListener::GrpcListener(GrpcListenerOptions options) : options_(options) {}

GrpcListener::~GrpcListener() { Stop(); }

GuardedAcceptorOptions GrpcListener::AcceptorOptions(const char* name,
                                                     std::atomic<uint64_t>* shed) const {
  GuardedAcceptorOptions o;
  o.name = name;
  o.descriptor_reserve = options_.descriptor_reserve;
  o.shed = shed;
  return o;
}

StatusOr<int> GrpcListener::ListenTcp(const std::string& address) {
  AIBO_ASSIGN_OR_RETURN(std::vector<tcp::endpoint> endpoints,
                        ResolveListen("listen", address));
  int port = 0;
  for (tcp::endpoint endpoint : endpoints) {
    if (port != 0) endpoint.port(static_cast<unsigned short>(port));
    GuardedAcceptor& acceptor =
        tcp_.emplace_back(io_, AcceptorOptions("listen", options_.shed_tcp),
                          [this](tcp::socket socket, int listener_fd) {
                            HandTcp(std::move(socket), listener_fd);
                          });
    Status s = acceptor.Listen(endpoint, address);
    if (!s.ok()) {
      tcp_.pop_back();
      // A name ("localhost") may resolve to a family the host lacks; the
      // first endpoint decides.
      if (port == 0) return s;
      continue;
    }
    port = acceptor.local_endpoint().port();
  }
  return port;
}

Status GrpcListener::ListenLocal(const std::string& path, mode_t mode,
                                 std::optional<gid_t> group) {
  AIBO_RETURN_IF_ERROR(FreeSocketPath(path));
  LocalGuardedAcceptor& acceptor =
      local_.emplace_back(io_, AcceptorOptions("local_socket", options_.shed_local),
                          [this](local::socket socket, int listener_fd) {
                            HandLocal(std::move(socket), listener_fd);
                          });
  Status s = acceptor.Listen(local::endpoint(path), path, [&] {
    local_path_ = path;  // bound: ours to remove from here on
    return SetSocketAccess(path, mode, group);
  });
  if (!s.ok()) {
    local_.pop_back();
    if (!local_path_.empty()) ::unlink(local_path_.c_str());
    local_path_.clear();
  }
  return s;
}

void GrpcListener::SetTargets(Targets targets) {
  MutexLock lock(&mu_);
  targets_ = targets;
  if (accepting_ || (targets.tcp == nullptr && targets.local == nullptr)) return;
  accepting_ = true;
  for (GuardedAcceptor& a : tcp_) a.Start();
  for (LocalGuardedAcceptor& a : local_) a.Start();
  thread_ = std::thread([this] { io_.run(); });
}

void GrpcListener::HandTcp(tcp::socket socket, int listener_fd) {
  boost::system::error_code ec;
  socket.set_option(tcp::no_delay(true), ec);
  const int fd = socket.release(ec);
  if (!ec) Hand(&Targets::tcp, fd, listener_fd);
}

void GrpcListener::HandLocal(local::socket socket, int listener_fd) {
  ucred peer{};
  socklen_t len = sizeof peer;
  if (::getsockopt(socket.native_handle(), SOL_SOCKET, SO_PEERCRED, &peer, &len) == 0) {
    spdlog::info("local_socket: connection from uid {} (pid {})", peer.uid, peer.pid);
  }
  boost::system::error_code ec;
  const int fd = socket.release(ec);
  if (!ec) Hand(&Targets::local, fd, listener_fd);
}

void GrpcListener::Hand(grpc::experimental::ExternalConnectionAcceptor* Targets::*which,
                        int fd, int listener_fd) {
  // gRPC reads and writes the descriptor without blocking and does not set
  // that itself for a connection handed to it; Asio's accept leaves it
  // blocking, and a blocking read stalls one of gRPC's pollers.
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) != 0) {
    ::close(fd);
    return;
  }
  MutexLock lock(&mu_);
  grpc::experimental::ExternalConnectionAcceptor* target = targets_.*which;
  if (target == nullptr) {
    ::close(fd);
    return;
  }
  grpc::experimental::ExternalConnectionAcceptor::NewConnectionParameters p;
  p.listener_fd = listener_fd;
  p.fd = fd;
  // gRPC owns the descriptor from here (it closes it when the server is not
  // running).
  target->HandleNewConnection(&p);
}

void GrpcListener::Stop() {
  if (thread_.joinable()) {
    // Closing the sockets ends the accepts and the back-off timers, and with
    // them the io_context's work.
    asio::post(io_, [this] {
      for (GuardedAcceptor& a : tcp_) a.Close();
      for (LocalGuardedAcceptor& a : local_) a.Close();
    });
    work_.reset();
    thread_.join();
  }
  tcp_.clear();
  local_.clear();
  if (!local_path_.empty()) ::unlink(local_path_.c_str());
  local_path_.clear();
}

}  // namespace aibo::server::detail
