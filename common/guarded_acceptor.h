// GuardedAcceptor: the one accept loop of every server here (aibod's gRPC
// port and Unix socket, /metrics, aibo-dash, aibo-sim's R-CODE port). It
// survives running out of file descriptors, which a plain async_accept loop
// does not: accept keeps failing with EMFILE while the connection it cannot
// take stays in the backlog, so the loop either spins or (gRPC 1.51's own
// listener) stops for good.
//
// - When accept fails with EMFILE/ENFILE, a spare descriptor
//   (common/spare_descriptor.h) is given up to take the pending connection
//   off the backlog, write it `farewell` and close it; any other failure is
//   retried after `retry`. The loop never ends and never spins, and it
//   serves again as soon as descriptors are free.
// - With descriptor_reserve > 0, a connection whose descriptor is within
//   that many of RLIMIT_NOFILE (descriptors are allocated lowest first, so
//   every lower one is in use) is shed the same way, so the process keeps
//   descriptors for the connections and files it already has.
// - The socket is bound without SO_REUSEPORT: a second process cannot bind
//   the same TCP port, and Listen fails naming it.
//
// Protocol is boost::asio::ip::tcp (GuardedAcceptor) or
// boost::asio::local::stream_protocol (LocalGuardedAcceptor).
//
// Thread-safety: every call on the io_context's thread, or before it runs;
// the callback runs there too.
#ifndef AIBO_COMMON_GUARDED_ACCEPTOR_H_
#define AIBO_COMMON_GUARDED_ACCEPTOR_H_

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>

// After <utility>, which boost/asio/awaitable.hpp needs and does not include.
// clang-format off
#include <boost/asio.hpp>
// clang-format on

#include "common/spare_descriptor.h"
#include "common/status.h"

namespace aibo {

struct GuardedAcceptorOptions {
  std::string name = "listener";         // for the log and errors ("gRPC", "/metrics")
  int descriptor_reserve = 0;            // 0: shed only when accept itself fails
  std::chrono::milliseconds retry{100};  // back-off after a failure it cannot shed
  std::string farewell;  // written (if the socket has room) to a shed connection
  std::atomic<uint64_t>* shed = nullptr;  // counts shed connections; may be null
};

template <typename Protocol>
class BasicGuardedAcceptor {
 public:
  using Socket = typename Protocol::socket;
  // Gets each connection and the listening socket's descriptor.
  using OnAccept = std::function<void(Socket, int listener_fd)>;

  BasicGuardedAcceptor(boost::asio::io_context& io, GuardedAcceptorOptions options,
                       OnAccept on_accept);

  // Opens and binds `endpoint`, runs `before_listen` (nothing can connect
  // yet: a Unix socket's mode and group are set there), then listens.
  // UNAVAILABLE naming options.name, `address` and why ("Address already in
  // use" when another process has it); before_listen's own error as it is.
  // The socket is closed again on any error.
  Status Listen(const typename Protocol::endpoint& endpoint, const std::string& address,
                const std::function<Status()>& before_listen = {});
  // The bound endpoint (the port a TCP port 0 became). REQUIRES: Listen succeeded.
  typename Protocol::endpoint local_endpoint() const;
  // Starts accepting. REQUIRES: Listen succeeded.
  void Start();
  // Stops accepting and closes the listening socket; pending callbacks end.
  void Close();

 private:
  void Accept();
  void OnAcceptError(const boost::system::error_code& ec);
  void Shed(Socket* socket);
  bool NearDescriptorLimit(int fd) const;

  const GuardedAcceptorOptions options_;
  OnAccept on_accept_;
  typename Protocol::acceptor acceptor_;
  boost::asio::steady_timer retry_;
  SpareDescriptor spare_;
  bool failing_ = false;     // logged once until a connection is taken again
  uint64_t shed_since_ = 0;  // connections shed while failing_, for the log
};

using GuardedAcceptor = BasicGuardedAcceptor<boost::asio::ip::tcp>;
using LocalGuardedAcceptor = BasicGuardedAcceptor<boost::asio::local::stream_protocol>;

}  // namespace aibo

#endif  // AIBO_COMMON_GUARDED_ACCEPTOR_H_
