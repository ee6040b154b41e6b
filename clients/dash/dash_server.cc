#include "clients/dash/dash_server.h"

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <utility>

#include "clients/dash/dash_model.h"
#include "clients/dash/detail/http_handler.h"
#include "common/guarded_acceptor.h"
#include "common/spare_descriptor.h"

namespace aibo::dash {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using detail::Request;
using detail::Response;

// How long the accept loop waits after an error it cannot shed a connection
// for: long enough not to spin, short enough that service resumes at once.
constexpr auto kAcceptRetry = std::chrono::milliseconds(50);

// A whole 503 reply written straight to a socket the server will not serve.
std::string BusyReply(std::string_view why) {
  const std::string body = nlohmann::json{{"error", std::string(why)}}.dump();
  return "HTTP/1.1 503 Service Unavailable\r\nServer: aibo-dash\r\n"
         "Content-Type: application/json\r\nRetry-After: 1\r\nConnection: close\r\n"
         "Content-Length: " +
         std::to_string(body.size()) + "\r\n\r\n" + body;
}

struct Shared {
  DashServerOptions options;
  detail::HttpHandlerOptions handler;
  asio::io_context io{1};
  asio::thread_pool blocking{1};  // aibod calls that may take a while
  std::atomic<size_t> connections{0};
  std::atomic<uint64_t> turned_away{0};
};

// Counts one open connection for as long as it lives; it moves with the
// socket when an HTTP connection becomes a WebSocket. Sessions may end on the
// blocking pool's thread (a mode change holds one), hence the atomic.
class ConnectionSlot {
 public:
  explicit ConnectionSlot(std::atomic<size_t>* count) : count_(count) { ++*count_; }
  ~ConnectionSlot() {
    if (count_ != nullptr) --*count_;
  }
  ConnectionSlot(ConnectionSlot&& other) noexcept
      : count_(std::exchange(other.count_, nullptr)) {}
  ConnectionSlot(const ConnectionSlot&) = delete;
  ConnectionSlot& operator=(const ConnectionSlot&) = delete;
  ConnectionSlot& operator=(ConnectionSlot&&) = delete;

 private:
  std::atomic<size_t>* count_;
};

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket socket, Shared* shared, ConnectionSlot slot)
      : ws_(std::move(socket)),
        shared_(shared),
        slot_(std::move(slot)),
        send_timer_(ws_.get_executor()) {}
  ~WsSession() {
    if (subscriber_) shared_->options.fan_out->Unsubscribe(subscriber_);
  }

  void Run(Request request) {
    // A page that answers no ping within idle_timeout is gone; one that sends
    // more than max_message_bytes in a message is refused before it is kept.
    auto timeout = websocket::stream_base::timeout::suggested(beast::role_type::server);
    timeout.idle_timeout = shared_->options.idle_timeout;
    timeout.keep_alive_pings = true;
    ws_.set_option(timeout);
    ws_.read_message_max(shared_->options.max_message_bytes);
    ws_.text(true);
    ws_.async_accept(request, [self = shared_from_this()](beast::error_code ec) {
      if (!ec) self->OnAccept();
    });
  }

 private:
  void OnAccept() {
    // Subscribe before taking the snapshot, so nothing between them is lost.
    std::weak_ptr<WsSession> weak = shared_from_this();
    auto executor = ws_.get_executor();
    subscriber_ = shared_->options.fan_out->Subscribe(shared_->options.client_queue,
                                                      [weak, executor] {
                                                        asio::post(executor, [weak] {
                                                          if (auto self = weak.lock())
                                                            self->Pump();
                                                        });
                                                      });
    pending_ = std::make_shared<const std::string>(
        DashModel::Envelope("snapshot", shared_->options.snapshot()));
    Pump();
    ReadLoop();
  }

  // Writes the next message unless a write is in flight.
  void Pump() {
    if (writing_ || closed_) return;
    if (!pending_) {
      FanOut::Message next;
      uint64_t dropped = 0;
      if (!subscriber_->Pop(&next, &dropped)) return;
      if (dropped > 0) {
        after_ = std::move(next);
        pending_ = std::make_shared<const std::string>(DashModel::Envelope(
            "dropped", "{\"count\":" + std::to_string(dropped) + "}"));
      } else {
        pending_ = std::move(next);
      }
    }
    current_ = std::move(pending_);
    pending_ = std::move(after_);
    after_.reset();
    writing_ = true;
    ArmSendTimer();
    ws_.async_write(asio::buffer(*current_),
                    [self = shared_from_this()](beast::error_code ec, size_t) {
                      self->writing_ = false;
                      ++self->writes_done_;
                      self->send_timer_.cancel();
                      self->current_.reset();
                      if (ec) {
                        self->Close();
                        return;
                      }
                      self->Pump();
                    });
  }

  // A page that takes no message for send_timeout stopped reading: dropped,
  // so it holds neither its queue nor a connection.
  void ArmSendTimer() {
    send_timer_.expires_after(shared_->options.send_timeout);
    send_timer_.async_wait(
        [weak = weak_from_this(), write = writes_done_](beast::error_code ec) {
          auto self = weak.lock();
          if (ec || !self || !self->writing_ || self->writes_done_ != write) return;
          self->Close();
        });
  }

  // The page sends nothing we need; reading notices when it goes away.
  void ReadLoop() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, size_t) {
      if (ec) {
        self->Close();
        return;
      }
      self->in_.consume(self->in_.size());
      self->ReadLoop();
    });
  }

  void Close() {
    if (closed_) return;
    closed_ = true;
    send_timer_.cancel();
    if (subscriber_) {
      shared_->options.fan_out->Unsubscribe(subscriber_);
      subscriber_.reset();
    }
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

  websocket::stream<beast::tcp_stream> ws_;
  Shared* shared_;
  ConnectionSlot slot_;
  asio::steady_timer send_timer_;
  std::shared_ptr<FanOut::Subscriber> subscriber_;
  FanOut::Message current_, pending_, after_;
  beast::flat_buffer in_;
  bool writing_ = false;
  bool closed_ = false;
  uint64_t writes_done_ = 0;  // tells a stale send timer from the current one
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket socket, Shared* shared, ConnectionSlot slot)
      : stream_(std::move(socket)), shared_(shared), slot_(std::move(slot)) {}

  void Read() {
    parser_.emplace();
    detail::LimitRequestParser(&*parser_);
    // The whole request within idle_timeout, so a slow or idle client cannot
    // keep its connection.
    stream_.expires_after(shared_->options.idle_timeout);
    http::async_read(
        stream_, buffer_, *parser_,
        [self = shared_from_this()](beast::error_code ec, size_t) { self->OnRead(ec); });
  }

 private:
  void OnRead(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == asio::error::eof ||
        ec == beast::error::timeout || ec == asio::error::operation_aborted) {
      Shutdown();
      return;
    }
    if (ec) {
      // Not HTTP we understand: say why and close.
      Send(detail::ParseErrorResponse(ec, version_));
      return;
    }
    Request request = parser_->release();
    keep_alive_ = request.keep_alive();
    version_ = request.version();
    detail::HttpAction action = detail::HandleRequest(request, shared_->handler);
    switch (action.kind) {
      case detail::HttpAction::Kind::kRespond:
        Send(std::move(action.response));
        return;
      case detail::HttpAction::Kind::kUpgrade:
        std::make_shared<WsSession>(stream_.release_socket(), shared_, std::move(*slot_))
            ->Run(std::move(request));
        slot_.reset();
        return;
      case detail::HttpAction::Kind::kSetMode:
        SetMode(std::move(action.mode), std::move(action.authorization));
        return;
      case detail::HttpAction::Kind::kClose:
        Shutdown();
        return;
    }
  }

  void SetMode(std::string mode, std::string authorization) {
    asio::post(shared_->blocking, [self = shared_from_this(), mode = std::move(mode),
                                   authorization = std::move(authorization)] {
      StatusOr<std::string> reply = self->shared_->options.set_mode(mode, authorization);
      asio::post(self->stream_.get_executor(), [self, reply = std::move(reply)] {
        self->Send(detail::ModeResponse(reply, self->version_, self->keep_alive_));
      });
    });
  }

  // `response` is complete; its keep-alive decides whether to read on.
  void Send(Response response) {
    response_ = std::make_shared<Response>(std::move(response));
    stream_.expires_after(shared_->options.send_timeout);  // a client that does not read
    http::async_write(stream_, *response_,
                      [self = shared_from_this()](beast::error_code ec, size_t) {
                        const bool keep_alive = self->response_->keep_alive();
                        self->response_.reset();
                        if (ec) return;
                        if (!keep_alive) {
                          self->Shutdown();
                          return;
                        }
                        self->Read();
                      });
  }

  void Shutdown() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
  }

  beast::tcp_stream stream_;
  Shared* shared_;
  std::optional<ConnectionSlot> slot_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<Response> response_;
  // Of the last request, for the mode reply and for parse errors after it.
  bool keep_alive_ = false;
  unsigned version_ = 11;
};

}  // namespace

struct DashServer::Impl {
  Shared shared;
  std::optional<GuardedAcceptor> acceptor;  // common/guarded_acceptor.h
  const std::string too_many =
      BusyReply("too many connections; aibo-dash --max-connections sets how many");
  std::thread thread;
  bool stopped = false;

  void OnConnection(tcp::socket socket) {
    if (shared.connections.load() >= shared.options.max_connections) {
      ++shared.turned_away;  // counted before the peer can see the close
      SendIfRoom(socket.native_handle(), too_many);
      return;  // the socket closes here
    }
    // Small messages go out at once, not after the page's delayed ACK.
    beast::error_code ignored;
    socket.set_option(tcp::no_delay(true), ignored);
    std::make_shared<HttpSession>(std::move(socket), &shared,
                                  ConnectionSlot(&shared.connections))
        ->Read();
  }
};

DashServer::DashServer(DashServerOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->shared.options = std::move(options);
  impl_->shared.handler = {impl_->shared.options.allow_remote,
                           impl_->shared.options.snapshot};
}

DashServer::~DashServer() { Stop(); }

StatusOr<int> DashServer::Start() {
  const DashServerOptions& o = impl_->shared.options;
  if (!o.fan_out || !o.snapshot || !o.set_mode) {
    return InvalidArgumentError(
        "DashServer: fan_out, snapshot and set_mode are required");
  }
  if (o.client_queue == 0 || o.max_message_bytes == 0 || o.max_connections == 0 ||
      o.idle_timeout.count() <= 0 || o.send_timeout.count() <= 0) {
    return InvalidArgumentError(
        "DashServer: client_queue, max_message_bytes, max_connections, idle_timeout "
        "and send_timeout must be positive");
  }
  StatusOr<HostPort> hp = ParseHostPort(o.listen, "--listen");
  if (!hp.ok()) return hp.status();
  if (!o.allow_remote && !IsLoopbackHost(hp->host)) {
    return InvalidArgumentError(
        "--listen " + o.listen +
        " is not a loopback address; the dashboard has no login of its own, so it "
        "listens on 127.0.0.1 unless you pass --allow-remote");
  }
  beast::error_code ec;
  const std::string host = hp->host == "localhost" ? "127.0.0.1" : hp->host;
  const auto ip = asio::ip::make_address(host, ec);
  if (ec) {
    return InvalidArgumentError("--listen: '" + hp->host +
                                "' is not an IP address (e.g. 127.0.0.1 or [::1])");
  }
  tcp::endpoint endpoint(ip, static_cast<unsigned short>(hp->port));
  // Out of descriptors, a connection is answered 503 and closed; the loop
  // neither spins nor ends.
  GuardedAcceptorOptions ao;
  ao.name = "--listen";
  ao.retry = kAcceptRetry;
  ao.farewell = BusyReply("out of file descriptors; try again");
  ao.shed = &impl_->shared.turned_away;
  Impl* impl = impl_.get();
  impl->acceptor.emplace(impl->shared.io, ao, [impl](tcp::socket socket, int) {
    impl->OnConnection(std::move(socket));
  });
  AIBO_RETURN_IF_ERROR(impl->acceptor->Listen(endpoint, o.listen));
  impl->acceptor->Start();
  impl->thread = std::thread([impl] { impl->shared.io.run(); });
  return static_cast<int>(impl->acceptor->local_endpoint().port());
}

void DashServer::Stop() {
  if (!impl_ || impl_->stopped) return;
  impl_->stopped = true;
  impl_->shared.io.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
  impl_->shared.blocking.join();
}

size_t DashServer::connections() const { return impl_->shared.connections.load(); }

uint64_t DashServer::turned_away() const { return impl_->shared.turned_away.load(); }

}  // namespace aibo::dash
