#include "rcode_bridge/sim/rcode_server.h"

#include <spdlog/spdlog.h>

#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <cstdio>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "common/guarded_acceptor.h"
#include "common/spare_descriptor.h"
#include "rcode_bridge/rcode_reader.h"

namespace aibo::sim {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;

namespace {

constexpr std::string_view kBusyLine = "ERROR: busy, another client is connected\r\n";
constexpr std::string_view kNoDescriptorsLine =
    "ERROR: busy, out of file descriptors\r\n";
// A failed accept that shedding cannot clear is retried after this.
constexpr std::chrono::milliseconds kAcceptRetry{100};

// Content bytes of a client line: 127 with the newline.
constexpr size_t kClientMaxContentBytes = rcode::kClientMaxLineBytes - 1;

using Clock = std::chrono::steady_clock;

// "60 s", "1.5 s".
std::string Seconds(std::chrono::milliseconds ms) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g s", static_cast<double>(ms.count()) / 1000.0);
  return buf;
}

}  // namespace

namespace detail {
class Session;
}  // namespace detail

class RcodeServer::Impl {
 public:
  Impl(SimControl* control, RcodeServerOptions options)
      : options_(std::move(options)),
        work_(asio::make_work_guard(io_)),
        acceptor_(io_, AcceptorOptions(),
                  [this](tcp::socket socket, int) { OnConnection(std::move(socket)); }),
        interpreter_(control, options_.interpreter) {}

  Status Listen();
  void Run() {
    thread_ = std::thread([this] { io_.run(); });
  }
  void Stop();
  uint16_t port() const { return port_; }

 private:
  // Out of descriptors, a connection is told so and closed
  // (common/guarded_acceptor.h); the loop never spins nor ends.
  static GuardedAcceptorOptions AcceptorOptions() {
    GuardedAcceptorOptions o;
    o.name = "R-CODE";
    o.retry = kAcceptRetry;
    o.farewell = std::string(kNoDescriptorsLine);
    return o;
  }
  void OnConnection(tcp::socket socket);
  void Refuse(tcp::socket socket);

  const RcodeServerOptions options_;
  asio::io_context io_;
  asio::executor_work_guard<asio::io_context::executor_type> work_;
  GuardedAcceptor acceptor_;
  RcodeInterpreter interpreter_;           // used on the I/O thread only
  std::weak_ptr<detail::Session> active_;  // the connected client, if any
  std::thread thread_;
  uint16_t port_ = 0;
  std::atomic<bool> stopped_{false};
};

namespace detail {

// One client connection. Lives as long as an I/O operation holds it.
class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, RcodeInterpreter* interpreter,
          const RcodeServerOptions* options)
      : socket_(std::move(socket)),
        interpreter_(interpreter),
        options_(options),
        reader_(rcode::ReaderOptions{kClientMaxContentBytes}),
        idle_timer_(socket_.get_executor()) {}

  void Start() {
    last_line_ = Clock::now();
    Send(interpreter_->Connect());
    Read();
    ArmIdleTimer();
  }

  // True once the client has gone or said @DISS: a new client may connect.
  bool done() const { return done_; }

  void Close() {
    done_ = true;
    idle_timer_.cancel();
    boost::system::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_both, ec);
    socket_.close(ec);
  }

 private:
  void Read() {
    socket_.async_read_some(asio::buffer(buf_), [self = shared_from_this()](
                                                    boost::system::error_code ec,
                                                    size_t n) { self->OnRead(ec, n); });
  }

  void OnRead(boost::system::error_code ec, size_t n) {
    if (ec) {
      events_.clear();
      reader_.Close(&events_);
      for (const auto& e : events_) {
        spdlog::debug("R-CODE client closed mid-line, dropped: {}",
                      rcode::EscapeForLog(e.text));
      }
      if (ec != asio::error::operation_aborted)
        spdlog::info("R-CODE client disconnected");
      Close();
      return;
    }
    events_.clear();
    reader_.Feed(std::string_view(buf_.data(), n), &events_);
    std::string out;
    bool keep_open = true;
    for (const rcode::ReaderEvent& e : events_) {
      switch (e.kind) {
        case rcode::EventKind::kLine:
        case rcode::EventKind::kError:
          last_line_ = Clock::now();
          keep_open = interpreter_->HandleLine(e.text, &out);
          break;
        case rcode::EventKind::kOverlong:
        case rcode::EventKind::kBinary:
          last_line_ = Clock::now();
          interpreter_->HandleFramingError(e, &out);
          break;
        case rcode::EventKind::kControl:
        case rcode::EventKind::kTruncated:
          break;
      }
      if (!keep_open) break;
    }
    Send(std::move(out));
    if (!keep_open) {
      spdlog::info("R-CODE client said @DISS");
      done_ = true;
      close_after_write_ = true;
      if (!writing_) Close();
      return;
    }
    if (unsent() >= options_->max_unsent_reply_bytes) {
      // Read on once the client has taken its replies (see OnWritten).
      reading_paused_ = true;
      return;
    }
    Read();
  }

  size_t unsent() const { return pending_.size() + writing_buf_.size(); }

  void ArmIdleTimer() {
    if (options_->idle_timeout.count() <= 0) return;
    idle_timer_.expires_at(last_line_ + options_->idle_timeout);
    idle_timer_.async_wait([self = shared_from_this()](boost::system::error_code ec) {
      if (!ec) self->OnIdleTimer();
    });
  }

  void OnIdleTimer() {
    if (done_) return;
    if (Clock::now() < last_line_ + options_->idle_timeout) return ArmIdleTimer();
    const std::string idle = Seconds(options_->idle_timeout);
    if (reading_paused_) {
      spdlog::warn("R-CODE client closed: its replies went unread for {} ({} bytes held)",
                   idle, unsent());
    } else {
      spdlog::info("R-CODE client closed: no line for {}", idle);
      if (!writing_) {
        SendIfRoom(socket_.native_handle(),
                   "ERROR: no line for " + idle + ", closing\r\n");
      }
    }
    Close();
  }

  void OnWritten() {
    writing_buf_.clear();
    WriteNext();
    if (reading_paused_ && !done_ && unsent() < options_->max_unsent_reply_bytes) {
      reading_paused_ = false;
      Read();
    }
  }

  void Send(std::string bytes) {
    pending_ += bytes;
    if (!writing_) WriteNext();
  }

  void WriteNext() {
    if (pending_.empty()) {
      if (close_after_write_) Close();
      return;
    }
    writing_buf_ = std::move(pending_);
    pending_.clear();
    writing_ = true;
    asio::async_write(socket_, asio::buffer(writing_buf_),
                      [self = shared_from_this()](boost::system::error_code ec, size_t) {
                        self->writing_ = false;
                        if (ec) {
                          if (ec != asio::error::operation_aborted)
                            spdlog::info("R-CODE client gone: {}", ec.message());
                          self->Close();
                          return;
                        }
                        self->OnWritten();
                      });
  }

  tcp::socket socket_;
  RcodeInterpreter* const interpreter_;  // shared by all sessions, one at a time
  const RcodeServerOptions* const options_;
  rcode::LineReader reader_;
  asio::steady_timer idle_timer_;
  Clock::time_point last_line_;
  std::array<char, 4096> buf_;
  std::vector<rcode::ReaderEvent> events_;
  std::string pending_;      // replies not yet handed to the socket
  std::string writing_buf_;  // the one write in flight
  bool writing_ = false;
  bool close_after_write_ = false;
  bool reading_paused_ = false;  // unsent replies over the bound
  bool done_ = false;
};

}  // namespace detail

Status RcodeServer::Impl::Listen() {
  if (options_.bind_address != "127.0.0.1" && options_.bind_address != "localhost") {
    return InvalidArgumentError(
        "aibo-sim binds 127.0.0.1 only (it has no authentication), not " +
        options_.bind_address);
  }
  if (options_.max_unsent_reply_bytes == 0) {
    return InvalidArgumentError("max_unsent_reply_bytes must be at least 1");
  }
  const tcp::endpoint endpoint(asio::ip::make_address_v4("127.0.0.1"), options_.port);
  AIBO_RETURN_IF_ERROR(
      acceptor_.Listen(endpoint, "127.0.0.1:" + std::to_string(options_.port)));
  port_ = acceptor_.local_endpoint().port();
  acceptor_.Start();
  return Status::Ok();
}

void RcodeServer::Impl::OnConnection(tcp::socket socket) {
  boost::system::error_code opt_ec;
  socket.set_option(tcp::no_delay(true), opt_ec);  // one small line per round trip
  const auto active = active_.lock();
  if (active && !active->done()) {
    Refuse(std::move(socket));
    return;
  }
  spdlog::info("R-CODE client connected");
  auto session =
      std::make_shared<detail::Session>(std::move(socket), &interpreter_, &options_);
  active_ = session;
  session->Start();
}

void RcodeServer::Impl::Refuse(tcp::socket socket) {
  spdlog::info("R-CODE client refused: another client is connected");
  auto held = std::make_shared<tcp::socket>(std::move(socket));
  asio::async_write(*held, asio::buffer(kBusyLine.data(), kBusyLine.size()),
                    [held](boost::system::error_code, size_t) {
                      boost::system::error_code ec;
                      held->shutdown(tcp::socket::shutdown_both, ec);
                      held->close(ec);
                    });
}

void RcodeServer::Impl::Stop() {
  if (stopped_.exchange(true)) return;
  asio::post(io_, [this] {
    acceptor_.Close();
    if (const auto active = active_.lock()) active->Close();
  });
  work_.reset();
  if (thread_.joinable()) thread_.join();
}

StatusOr<std::unique_ptr<RcodeServer>> RcodeServer::Start(SimControl* control,
                                                          RcodeServerOptions options) {
  auto impl = std::make_unique<Impl>(control, std::move(options));
  AIBO_RETURN_IF_ERROR(impl->Listen());
  impl->Run();
  return std::unique_ptr<RcodeServer>(new RcodeServer(std::move(impl)));
}

RcodeServer::RcodeServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

RcodeServer::~RcodeServer() { Stop(); }

uint16_t RcodeServer::port() const { return impl_->port(); }

void RcodeServer::Stop() { impl_->Stop(); }

}  // namespace aibo::sim
