// GrpcListener: aibod's gRPC listeners (the TCP port and the Unix socket),
// accepted by aibod rather than by gRPC.
//
// gRPC 1.51 (Debian 12) stops accepting for good on the first accept4 error
// that is not EAGAIN/ECONNABORTED: its tcp_server_posix logs "Failed accept4:
// Too many open files" and deactivates the listener, and it has no
// connection cap (GRPC_ARG_MAX_ALLOWED_INCOMING_CONNECTIONS came later). So
// aibod binds its sockets itself, accepts them with common/guarded_acceptor
// (survives EMFILE, sheds connections near the descriptor limit), and hands
// each connection to a gRPC server through an ExternalConnectionAcceptor,
// one per listener, so each keeps its own credentials (TLS or not on TCP,
// always plaintext on the socket) and the handshake timeout applies.
//
// Sockets are bound once, without SO_REUSEPORT: a second aibod on the port
// or the socket fails to start naming it. The start-up server hands both
// listeners to the running server by switching where connections go
// (SetTargets); the port never closes meanwhile.
//
// Each connection on the socket logs the peer's uid and pid (SO_PEERCRED):
// the socket is trusted by its file permissions, so who came in is recorded.
//
// Thread-safety: Listen*, Stop from one thread; SetTargets from any.
#ifndef AIBO_SERVER_DETAIL_GRPC_LISTENER_H_
#define AIBO_SERVER_DETAIL_GRPC_LISTENER_H_

#include <grpcpp/server_builder.h>
#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <list>
#include <optional>
#include <string>
#include <thread>
#include <utility>

// After <utility>, which boost/asio/awaitable.hpp needs and does not include.
// clang-format off
#include <boost/asio.hpp>
// clang-format on

#include "common/guarded_acceptor.h"
#include "common/mutex.h"
#include "common/status.h"
#include "common/thread_annotations.h"

namespace aibo::server::detail {

struct GrpcListenerOptions {
  int descriptor_reserve = 32;                  // see GuardedAcceptorOptions
  std::atomic<uint64_t>* shed_tcp = nullptr;    // shed connections; may be null
  std::atomic<uint64_t>* shed_local = nullptr;  // likewise on the socket
};

class GrpcListener {
 public:
  // Where connections go; null closes them.
  struct Targets {
    grpc::experimental::ExternalConnectionAcceptor* tcp = nullptr;
    grpc::experimental::ExternalConnectionAcceptor* local = nullptr;
  };

  explicit GrpcListener(GrpcListenerOptions options);
  ~GrpcListener();  // Stop()

  // Binds every endpoint "host:port" resolves to (the same port on each);
  // returns the port. INVALID_ARGUMENT for an address that does not resolve,
  // UNAVAILABLE naming the address and port when it cannot be bound
  // (another process listens there). Connections wait in the kernel's
  // backlog until the first SetTargets.
  StatusOr<int> ListenTcp(const std::string& address);
  // Binds the Unix socket `path` (detail/local_socket.h: a stale socket file
  // is replaced; the errors FreeSocketPath and SetSocketAccess name) with
  // `mode` and `group` set before anyone can connect.
  Status ListenLocal(const std::string& path, mode_t mode, std::optional<gid_t> group);
  bool has_tcp() const { return !tcp_.empty(); }
  bool has_local() const { return !local_.empty(); }

  // Where accepted connections go from now on (the first call starts
  // accepting). An acceptor must stay alive until replaced or Stop returned.
  void SetTargets(Targets targets) EXCLUDES(mu_);
  // Stops accepting, closes the sockets and removes the socket file.
  void Stop();

 private:
  GuardedAcceptorOptions AcceptorOptions(const char* name,
                                         std::atomic<uint64_t>* shed) const;
  void HandTcp(boost::asio::ip::tcp::socket socket, int listener_fd) EXCLUDES(mu_);
  void HandLocal(boost::asio::local::stream_protocol::socket socket, int listener_fd)
      EXCLUDES(mu_);
  void Hand(grpc::experimental::ExternalConnectionAcceptor* Targets::*which, int fd,
            int listener_fd) EXCLUDES(mu_);

  const GrpcListenerOptions options_;
  boost::asio::io_context io_{1};
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work_{
      io_.get_executor()};
  // One per endpoint; used on io_'s thread once it runs.
  std::list<GuardedAcceptor> tcp_;
  std::list<LocalGuardedAcceptor> local_;
  std::string local_path_;  // removed by Stop
  std::thread thread_;
  Mutex mu_;
  Targets targets_ GUARDED_BY(mu_);
  bool accepting_ GUARDED_BY(mu_) = false;
};

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_GRPC_LISTENER_H_
