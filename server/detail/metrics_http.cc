#include "server/detail/metrics_http.h"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <optional>
#include <thread>

#include "common/guarded_acceptor.h"
#include "server/detail/listen_address.h"

namespace aibo::server::detail {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

constexpr std::string_view kBusy =
    "HTTP/1.1 503 Service Unavailable\r\nConnection: close\r\nContent-Length: 0\r\n\r\n";

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, const std::function<std::string()>* render)
      : stream_(std::move(socket)), render_(render) {}
  void Start() {
    stream_.expires_after(std::chrono::seconds(5));
    http::async_read(stream_, buffer_, request_,
                     [self = shared_from_this()](beast::error_code ec, size_t) {
                       if (!ec) self->Respond();
                     });
  }

 private:
  void Respond() {
    response_.version(request_.version());
    response_.keep_alive(false);
    if (request_.method() == http::verb::get && request_.target() == "/metrics") {
      response_.result(http::status::ok);
      response_.set(http::field::content_type, "text/plain; version=0.0.4");
      response_.body() = (*render_)();
    } else {
      response_.result(http::status::not_found);
      response_.body() = "try /metrics\n";
    }
    response_.prepare_payload();
    http::async_write(stream_, response_,
                      [self = shared_from_this()](beast::error_code, size_t) {
                        beast::error_code ec;
                        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
                      });
  }

  beast::tcp_stream stream_;
  const std::function<std::string()>* render_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> request_;
  http::response<http::string_body> response_;
};

}  // namespace

struct MetricsHttpServer::Impl {
  std::function<std::string()> render;
  MetricsHttpOptions options;
  asio::io_context io{1};
  std::optional<GuardedAcceptor> acceptor;
  std::thread thread;
};

MetricsHttpServer::MetricsHttpServer(std::function<std::string()> render,
                                     MetricsHttpOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->render = std::move(render);
  impl_->options = options;
}

MetricsHttpServer::~MetricsHttpServer() { Stop(); }

StatusOr<int> MetricsHttpServer::Start(const std::string& address) {
  AIBO_ASSIGN_OR_RETURN(std::vector<tcp::endpoint> endpoints,
                        ResolveListen("metrics_listen", address));
  GuardedAcceptorOptions o;
  o.name = "metrics_listen";
  o.descriptor_reserve = impl_->options.descriptor_reserve;
  o.farewell = std::string(kBusy);
  o.shed = impl_->options.shed;
  Impl* impl = impl_.get();
  impl->acceptor.emplace(impl->io, o, [impl](tcp::socket socket, int) {
    std::make_shared<Session>(std::move(socket), &impl->render)->Start();
  });
  AIBO_RETURN_IF_ERROR(impl->acceptor->Listen(endpoints.front(), address));
  impl->acceptor->Start();
  impl->thread = std::thread([impl] { impl->io.run(); });
  return static_cast<int>(impl->acceptor->local_endpoint().port());
}

void MetricsHttpServer::Stop() {
  if (!impl_ || !impl_->thread.joinable()) return;
  impl_->io.stop();
  impl_->thread.join();
}

}  // namespace aibo::server::detail
