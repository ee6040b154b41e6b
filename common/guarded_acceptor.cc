#include "common/guarded_acceptor.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>

namespace aibo {

namespace asio = boost::asio;

template <typename Protocol>
BasicGuardedAcceptor<Protocol>::BasicGuardedAcceptor(asio::io_context& io,
                                                     GuardedAcceptorOptions options,
                                                     OnAccept on_accept)
    : options_(std::move(options)),
      on_accept_(std::move(on_accept)),
      acceptor_(io),
      retry_(io) {}

template <typename Protocol>
Status BasicGuardedAcceptor<Protocol>::Listen(
    const typename Protocol::endpoint& endpoint, const std::string& address,
    const std::function<Status()>& before_listen) {
  boost::system::error_code ec;
  acceptor_.open(endpoint.protocol(), ec);
  if constexpr (std::is_same_v<Protocol, asio::ip::tcp>) {
    // SO_REUSEADDR only lets a restarted daemon bind past TIME_WAIT; without
    // SO_REUSEPORT a second listener on the port still fails.
    if (!ec) acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec && endpoint.protocol() == asio::ip::tcp::v6()) {
      acceptor_.set_option(asio::ip::v6_only(true), ec);
    }
  }
  if (!ec) acceptor_.bind(endpoint, ec);
  std::string where = address;
  if constexpr (std::is_same_v<Protocol, asio::ip::tcp>) {
    where += " (port " + std::to_string(endpoint.port()) + ")";
  }
  if (ec) {
    acceptor_.close();
    return UnavailableError(options_.name + ": cannot listen on " + where + ": " +
                            ec.message());
  }
  if (before_listen) {
    if (Status s = before_listen(); !s.ok()) {
      acceptor_.close();
      return s;
    }
  }
  acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    acceptor_.close();
    return UnavailableError(options_.name + ": cannot listen on " + where + ": " +
                            ec.message());
  }
  return Status::Ok();
}

template <typename Protocol>
typename Protocol::endpoint BasicGuardedAcceptor<Protocol>::local_endpoint() const {
  return acceptor_.local_endpoint();
}

template <typename Protocol>
void BasicGuardedAcceptor<Protocol>::Start() {
  Accept();
}

template <typename Protocol>
void BasicGuardedAcceptor<Protocol>::Close() {
  retry_.cancel();
  boost::system::error_code ec;
  acceptor_.close(ec);
}

template <typename Protocol>
bool BasicGuardedAcceptor<Protocol>::NearDescriptorLimit(int fd) const {
  if (options_.descriptor_reserve <= 0) return false;
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) {
    return false;
  }
  return static_cast<rlim_t>(fd) + static_cast<rlim_t>(options_.descriptor_reserve) >=
         limit.rlim_cur;
}

template <typename Protocol>
void BasicGuardedAcceptor<Protocol>::Shed(Socket* socket) {
  // Counted before the peer can see the farewell.
  if (options_.shed != nullptr) options_.shed->fetch_add(1);
  ++shed_since_;
  SendIfRoom(socket->native_handle(), options_.farewell);
  boost::system::error_code ec;
  socket->close(ec);
}

template <typename Protocol>
void BasicGuardedAcceptor<Protocol>::Accept() {
  acceptor_.async_accept([this](boost::system::error_code ec, Socket socket) {
    if (!acceptor_.is_open() || ec == asio::error::operation_aborted) return;  // Close()
    if (ec) return OnAcceptError(ec);
    if (NearDescriptorLimit(socket.native_handle())) {
      if (!failing_) {
        spdlog::warn("{}: fewer than {} file descriptors free; turning connections away",
                     options_.name, options_.descriptor_reserve);
        failing_ = true;
      }
      Shed(&socket);
      Accept();
      return;
    }
    if (failing_) {
      spdlog::info("{}: accepting again; {} connection(s) turned away meanwhile",
                   options_.name, shed_since_);
      failing_ = false;
      shed_since_ = 0;
    }
    on_accept_(std::move(socket), acceptor_.native_handle());
    Accept();
  });
}

template <typename Protocol>
void BasicGuardedAcceptor<Protocol>::OnAcceptError(const boost::system::error_code& ec) {
  if (!failing_) {
    spdlog::warn("{}: accept failed: {}; turning connections away until it works",
                 options_.name, ec.message());
    failing_ = true;
  }
  const bool out_of_descriptors =
      ec == asio::error::no_descriptors ||
      ec == boost::system::errc::too_many_files_open_in_system;
  if (out_of_descriptors) {
    // Counted before the peer can see the farewell; taken back when nothing
    // was shed.
    if (options_.shed != nullptr) options_.shed->fetch_add(1);
    if (spare_.ShedOne(acceptor_.native_handle(), options_.farewell)) {
      ++shed_since_;
      Accept();
      return;
    }
    if (options_.shed != nullptr) options_.shed->fetch_sub(1);
  }
  retry_.expires_after(options_.retry);
  retry_.async_wait([this](boost::system::error_code e) {
    if (e || !acceptor_.is_open()) return;
    spare_.Reserve();
    Accept();
  });
}

template class BasicGuardedAcceptor<asio::ip::tcp>;
template class BasicGuardedAcceptor<asio::local::stream_protocol>;

}  // namespace aibo
