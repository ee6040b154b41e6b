#include "clients/dash/dash_server.h"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "clients/dash/dash_model.h"
#include "clients/dash/detail/http_handler.h"

namespace aibo::dash {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using detail::Request;
using detail::Response;

struct Shared {
  DashServerOptions options;
  detail::HttpHandlerOptions handler;
  asio::io_context io{1};
  asio::thread_pool blocking{1};  // aibod calls that may take a while
};

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket socket, Shared* shared)
      : ws_(std::move(socket)), shared_(shared) {}
  ~WsSession() {
    if (subscriber_) shared_->options.fan_out->Unsubscribe(subscriber_);
  }

  void Run(Request request) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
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
    ws_.async_write(asio::buffer(*current_),
                    [self = shared_from_this()](beast::error_code ec, size_t) {
                      self->writing_ = false;
                      self->current_.reset();
                      if (ec) {
                        self->Close();
                        return;
                      }
                      self->Pump();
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
    if (subscriber_) {
      shared_->options.fan_out->Unsubscribe(subscriber_);
      subscriber_.reset();
    }
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

  websocket::stream<beast::tcp_stream> ws_;
  Shared* shared_;
  std::shared_ptr<FanOut::Subscriber> subscriber_;
  FanOut::Message current_, pending_, after_;
  beast::flat_buffer in_;
  bool writing_ = false;
  bool closed_ = false;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket socket, Shared* shared)
      : stream_(std::move(socket)), shared_(shared) {}

  void Read() {
    parser_.emplace();
    detail::LimitRequestParser(&*parser_);
    stream_.expires_after(std::chrono::seconds(60));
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
        std::make_shared<WsSession>(stream_.release_socket(), shared_)
            ->Run(std::move(request));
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
  tcp::acceptor acceptor{shared.io};
  std::thread thread;
  bool stopped = false;

  void Accept() {
    acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
      if (ec) return;
      // Small messages go out at once, not after the page's delayed ACK.
      beast::error_code ignored;
      socket.set_option(tcp::no_delay(true), ignored);
      std::make_shared<HttpSession>(std::move(socket), &shared)->Read();
      Accept();
    });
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
  impl_->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl_->acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) impl_->acceptor.bind(endpoint, ec);
  if (!ec) impl_->acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec)
    return UnavailableError("--listen: cannot listen on " + o.listen + ": " +
                            ec.message());
  const int bound = impl_->acceptor.local_endpoint().port();
  impl_->Accept();
  impl_->thread = std::thread([this] { impl_->shared.io.run(); });
  return bound;
}

void DashServer::Stop() {
  if (!impl_ || impl_->stopped) return;
  impl_->stopped = true;
  impl_->shared.io.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
  impl_->shared.blocking.join();
}

}  // namespace aibo::dash
