#include "rcode_bridge/robot_client.h"

#include <array>
#include <boost/asio.hpp>
#include <deque>
#include <limits>
#include <optional>
#include <thread>
#include <utility>

#include "rcode_bridge/rcode_reader.h"

namespace aibo::rcode {

namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

constexpr size_t kMaxPrintValues = 5;

std::string Ms(std::chrono::milliseconds ms) {
  return std::to_string(ms.count()) + " ms";
}

bool IsVariableName(std::string_view name) {
  if (name.empty()) return false;
  for (const char c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
                    (c >= '0' && c <= '9') || c == '_';
    if (!ok) return false;
  }
  return true;
}

std::optional<int> ToInt(long v) {
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    return std::nullopt;
  return static_cast<int>(v);
}

}  // namespace

class RobotClient::Impl {
 public:
  explicit Impl(RobotClientOptions options)
      : options_(std::move(options)), socket_(io_) {}

  ~Impl() { Close(); }

  Status Connect() {
    Close();
    banner_.clear();
    const std::string where = options_.host + ":" + std::to_string(options_.port);
    boost::system::error_code result;
    bool done = false;
    tcp::resolver resolver(io_);
    resolver.async_resolve(
        options_.host, std::to_string(options_.port),
        [&](const boost::system::error_code& ec, const tcp::resolver::results_type& eps) {
          if (ec) {
            result = ec;
            done = true;
            return;
          }
          asio::async_connect(
              socket_, eps,
              [&](const boost::system::error_code& ec2, const tcp::endpoint&) {
                result = ec2;
                done = true;
              });
        });
    io_.restart();
    io_.run_for(options_.connect_timeout);
    if (!done) {
      resolver.cancel();
      boost::system::error_code ignored;
      socket_.close(ignored);
      io_.restart();
      io_.run();
      return UnavailableError("connecting to " + where + " timed out after " +
                              Ms(options_.connect_timeout));
    }
    if (result) {
      Close();
      return UnavailableError("cannot connect to " + where + ": " + result.message());
    }
    boost::system::error_code ignored;
    socket_.set_option(tcp::no_delay(true), ignored);
    connected_ = true;

    const auto deadline = Clock::now() + options_.banner_timeout;
    bool ready = false;
    uint64_t lines = 0;
    std::string last;  // the last banner line, for the error message
    while (true) {
      StatusOr<ReaderEvent> e =
          NextEvent(deadline, "<READY> banner", options_.banner_timeout);
      if (!e.ok()) {
        std::string seen;
        if (lines > 0) {
          seen = " (after " + std::to_string(lines) + " banner lines, the last '" +
                 QuoteForError(last) + "')";
        }
        return Status(e.status().code(), e.status().message() + seen)
            .WithContext("connecting to " + where);
      }
      if (e->kind == EventKind::kControl) {
        if (ready && e->control == ControlByte::kAck) return Status::Ok();
        continue;
      }
      if (e->kind == EventKind::kLine && e->text == "<READY>") {
        ready = true;
        continue;
      }
      ++lines;
      last = std::move(e->text);
      if (banner_.size() < options_.max_banner_lines) {
        banner_.push_back(e->kind == EventKind::kLine ? last : EscapeForLog(last));
      }
    }
  }

  void Disconnect() {
    if (connected_) {
      const std::string bye = "@DISS\n";
      (void)Write(bye, Clock::now() + std::chrono::milliseconds(500));
    }
    Close();
  }

  bool connected() const { return connected_; }
  const std::vector<std::string>& banner() const { return banner_; }

  Status Send(std::string_view statement) {
    AIBO_ASSIGN_OR_RETURN(const std::string line, BuildCommandLine(statement));
    if (!connected_) return NotConnected();
    const std::string fence = "// fence " + std::to_string(++fence_seq_);
    const auto deadline = Clock::now() + options_.reply_timeout;
    AIBO_RETURN_IF_ERROR(Write(line + fence + "\n", deadline));
    const std::string_view sent(line.data(), line.size() - 1);
    AIBO_RETURN_IF_ERROR(AwaitEcho(sent, deadline));
    Status first_error;
    while (true) {
      AIBO_ASSIGN_OR_RETURN(ReaderEvent e,
                            NextEvent(deadline, "reply", options_.reply_timeout));
      if (e.kind == EventKind::kLine && e.text == fence) return first_error;
      if (e.kind == EventKind::kError && first_error.ok()) {
        first_error = RobotError(sent, e);
        continue;
      }
      Queue(std::move(e));
    }
  }

  StatusOr<int> Get(std::string_view var) {
    if (!IsVariableName(var)) {
      return InvalidArgumentError("not a variable name: '" + EscapeForLog(var) + "'");
    }
    AIBO_ASSIGN_OR_RETURN(const std::string line,
                          BuildCommandLine("GET:" + std::string(var)));
    if (!connected_) return NotConnected();
    const auto deadline = Clock::now() + options_.reply_timeout;
    AIBO_RETURN_IF_ERROR(Write(line, deadline));
    const std::string_view sent(line.data(), line.size() - 1);
    AIBO_RETURN_IF_ERROR(AwaitEcho(sent, deadline));
    while (true) {
      AIBO_ASSIGN_OR_RETURN(ReaderEvent e,
                            NextEvent(deadline, "GET value", options_.reply_timeout));
      if (e.kind == EventKind::kError) return RobotError(sent, e);
      if (e.kind == EventKind::kLine) {
        const StatusOr<long> v = ParseGetValue(e.text);
        if (v.ok()) {
          const std::optional<int> i = ToInt(*v);
          if (!i)
            return InvalidArgumentError("value of " + std::string(var) +
                                        " does not fit an int: " + QuoteForError(e.text));
          return *i;
        }
      }
      Queue(std::move(e));
    }
  }

  StatusOr<std::vector<int>> ReadSensors(std::span<const std::string> names) {
    if (names.empty()) return InvalidArgumentError("ReadSensors needs at least one name");
    for (const std::string& n : names) {
      if (!IsVariableName(n)) {
        return InvalidArgumentError("not a variable name: '" + EscapeForLog(n) + "'");
      }
    }
    struct Chunk {
      std::string line;
      size_t first = 0;
      size_t count = 0;
    };
    std::vector<Chunk> chunks;
    std::string batch;
    for (size_t first = 0; first < names.size();) {
      size_t count = std::min(kMaxPrintValues, names.size() - first);
      while (true) {
        std::string format;
        for (size_t i = 0; i < count; ++i) format += i == 0 ? "%d" : " %d";
        StatusOr<std::string> line = BuildPrintLine(format, names.subspan(first, count));
        if (line.ok()) {
          batch += *line;
          chunks.push_back({std::move(*line), first, count});
          break;
        }
        if (count == 1) {
          return InvalidArgumentError("variable name too long for a PRINT line: '" +
                                      names[first] + "'");
        }
        --count;
      }
      first += count;
    }
    if (!connected_) return NotConnected();
    const auto deadline = Clock::now() + options_.reply_timeout;
    AIBO_RETURN_IF_ERROR(Write(batch, deadline));
    std::vector<int> values(names.size(), 0);
    Status first_error;
    for (const Chunk& chunk : chunks) {
      const std::string_view sent(chunk.line.data(), chunk.line.size() - 1);
      AIBO_RETURN_IF_ERROR(AwaitEcho(sent, deadline));
      while (true) {
        AIBO_ASSIGN_OR_RETURN(
            ReaderEvent e, NextEvent(deadline, "PRINT values", options_.reply_timeout));
        if (e.kind == EventKind::kError) {
          if (first_error.ok()) first_error = RobotError(sent, e);
          break;
        }
        if (e.kind == EventKind::kLine) {
          if (const StatusOr<std::vector<int>> v = ParsePrintValues(e.text, chunk.count);
              v.ok()) {
            std::copy(v->begin(), v->end(),
                      values.begin() + static_cast<long>(chunk.first));
            break;
          }
        }
        Queue(std::move(e));
      }
    }
    if (!first_error.ok()) return first_error;
    return values;
  }

  Status WaitIdle(std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (true) {
      AIBO_ASSIGN_OR_RETURN(const int wait, Get("Wait"));
      if (wait <= 0) return Status::Ok();
      if (Clock::now() + options_.wait_poll_interval >= deadline) {
        return DeadlineExceededError("robot still busy (Wait=" + std::to_string(wait) +
                                     ") after " + Ms(timeout));
      }
      std::this_thread::sleep_for(options_.wait_poll_interval);
    }
  }

  std::vector<RobotEvent> TakeEvents() {
    std::vector<RobotEvent> out(std::make_move_iterator(events_.begin()),
                                std::make_move_iterator(events_.end()));
    events_.clear();
    return out;
  }

  uint64_t dropped_events() const { return dropped_events_; }

 private:
  static Status NotConnected() { return UnavailableError("not connected to the robot"); }

  static Status RobotError(std::string_view sent, const ReaderEvent& e) {
    return InvalidArgumentError("robot rejected '" + std::string(sent) +
                                "': " + QuoteForError(e.text));
  }

  void Close() {
    boost::system::error_code ignored;
    if (socket_.is_open()) {
      socket_.shutdown(tcp::socket::shutdown_both, ignored);
      socket_.close(ignored);
    }
    std::vector<ReaderEvent> discard;
    reader_.Close(&discard);
    pending_.clear();
    connected_ = false;
  }

  Status Write(const std::string& bytes, Clock::time_point deadline) {
    if (!connected_) return NotConnected();
    boost::system::error_code result;
    bool done = false;
    asio::async_write(socket_, asio::buffer(bytes),
                      [&](const boost::system::error_code& ec, size_t) {
                        result = ec;
                        done = true;
                      });
    io_.restart();
    const auto now = Clock::now();
    io_.run_for(deadline > now ? deadline - now : Clock::duration::zero());
    if (!done) {
      Close();
      io_.restart();
      io_.run();
      return UnavailableError("writing to the robot timed out");
    }
    if (result) {
      Close();
      return UnavailableError("writing to the robot failed: " + result.message());
    }
    return Status::Ok();
  }

  // Skips (queues) everything up to the echo of the line just sent.
  Status AwaitEcho(std::string_view sent, Clock::time_point deadline) {
    while (true) {
      AIBO_ASSIGN_OR_RETURN(ReaderEvent e,
                            NextEvent(deadline, "echo", options_.reply_timeout));
      if (e.kind == EventKind::kLine && e.text == sent) return Status::Ok();
      Queue(std::move(e));
    }
  }

  // The next reader event; reads the socket as needed. On silence, an overrun
  // deadline or a close, closes the connection and returns UNAVAILABLE.
  StatusOr<ReaderEvent> NextEvent(Clock::time_point deadline, std::string_view what,
                                  std::chrono::milliseconds budget) {
    while (pending_.empty()) {
      if (!connected_) return NotConnected();
      const auto now = Clock::now();
      if (now >= deadline) {
        Close();
        return UnavailableError("no complete " + std::string(what) +
                                " from the robot within " + Ms(budget));
      }
      const auto left = deadline - now;
      const bool silence_bound = options_.silence_timeout <= left;
      const Clock::duration wait =
          silence_bound ? Clock::duration(options_.silence_timeout) : left;
      boost::system::error_code result;
      size_t n = 0;
      bool done = false;
      socket_.async_read_some(asio::buffer(buf_),
                              [&](const boost::system::error_code& ec, size_t got) {
                                result = ec;
                                n = got;
                                done = true;
                              });
      io_.restart();
      io_.run_for(wait);
      if (!done) {
        boost::system::error_code ignored;
        socket_.cancel(ignored);
        io_.restart();
        io_.run();
        if (result || n == 0) {
          Close();
          if (silence_bound) {
            return UnavailableError("robot silent for " + Ms(options_.silence_timeout) +
                                    " while waiting for " + std::string(what));
          }
          return UnavailableError("no complete " + std::string(what) +
                                  " from the robot within " + Ms(budget));
        }
      } else if (result) {
        std::vector<ReaderEvent> tail;
        reader_.Close(&tail);
        std::string cut;
        for (const ReaderEvent& e : tail) {
          if (e.kind == EventKind::kTruncated) cut = QuoteForError(e.text);
        }
        Close();
        if (!cut.empty()) {
          return UnavailableError("robot closed the connection mid-line ('" + cut +
                                  "') while waiting for " + std::string(what));
        }
        return UnavailableError("robot closed the connection while waiting for " +
                                std::string(what) + ": " + result.message());
      }
      std::vector<ReaderEvent> out;
      reader_.Feed(std::string_view(buf_.data(), n), &out);
      for (ReaderEvent& e : out) pending_.push_back(std::move(e));
    }
    ReaderEvent e = std::move(pending_.front());
    pending_.pop_front();
    return e;
  }

  // Keeps an event that answered no request.
  void Queue(ReaderEvent e) {
    RobotEvent r;
    switch (e.kind) {
      case EventKind::kControl:
        if (e.control == ControlByte::kAck) return;
        r.kind = e.control == ControlByte::kSyn ? RobotEvent::Kind::kSyn
                                                : RobotEvent::Kind::kNak;
        break;
      case EventKind::kLine:
        r.kind = RobotEvent::Kind::kLine;
        r.text = std::move(e.text);
        break;
      case EventKind::kError:
        r.kind = RobotEvent::Kind::kError;
        r.text = std::move(e.text);
        break;
      case EventKind::kOverlong:
      case EventKind::kBinary:
      case EventKind::kTruncated:
        r.kind = RobotEvent::Kind::kMalformed;
        r.text = EscapeForLog(e.text);
        break;
    }
    if (events_.size() >= options_.max_queued_events) {
      if (events_.empty()) {
        ++dropped_events_;
        return;
      }
      events_.pop_front();
      ++dropped_events_;
    }
    events_.push_back(std::move(r));
  }

  const RobotClientOptions options_;
  asio::io_context io_;
  tcp::socket socket_;
  LineReader reader_;
  std::deque<ReaderEvent> pending_;
  std::deque<RobotEvent> events_;
  uint64_t dropped_events_ = 0;
  std::vector<std::string> banner_;
  std::array<char, 4096> buf_{};
  uint64_t fence_seq_ = 0;
  bool connected_ = false;
};

RobotClient::RobotClient(RobotClientOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {}
RobotClient::~RobotClient() = default;

Status RobotClient::Connect() { return impl_->Connect(); }
void RobotClient::Disconnect() { impl_->Disconnect(); }
bool RobotClient::connected() const { return impl_->connected(); }
const std::vector<std::string>& RobotClient::banner() const { return impl_->banner(); }
Status RobotClient::Send(std::string_view statement) { return impl_->Send(statement); }
StatusOr<int> RobotClient::Get(std::string_view var) { return impl_->Get(var); }
StatusOr<std::vector<int>> RobotClient::ReadSensors(std::span<const std::string> names) {
  return impl_->ReadSensors(names);
}
Status RobotClient::WaitIdle(std::chrono::milliseconds timeout) {
  return impl_->WaitIdle(timeout);
}
std::vector<RobotEvent> RobotClient::TakeEvents() { return impl_->TakeEvents(); }
uint64_t RobotClient::dropped_events() const { return impl_->dropped_events(); }

}  // namespace aibo::rcode
