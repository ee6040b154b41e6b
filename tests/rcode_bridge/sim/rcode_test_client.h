// A blocking R-CODE client for tests: connects to 127.0.0.1, sends lines, and
// returns what comes back as LineReader events, with a timeout so a broken
// server fails the test instead of hanging it. Not thread-safe.
#ifndef AIBO_TESTS_RCODE_BRIDGE_SIM_RCODE_TEST_CLIENT_H_
#define AIBO_TESTS_RCODE_BRIDGE_SIM_RCODE_TEST_CLIENT_H_

#include <poll.h>
#include <sys/socket.h>

#include <boost/asio.hpp>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "rcode_bridge/rcode_reader.h"

namespace aibo::testing {

class RcodeTestClient {
 public:
  RcodeTestClient() : socket_(io_) {}

  // True when connected to 127.0.0.1:port.
  bool Connect(uint16_t port) {
    boost::system::error_code ec;
    socket_.connect({boost::asio::ip::make_address_v4("127.0.0.1"), port}, ec);
    if (!ec) socket_.set_option(boost::asio::ip::tcp::no_delay(true), ec);
    return !ec;
  }

  // Connect() and ReadBanner() through its final ACK.
  bool ConnectPastBanner(uint16_t port) {
    return Connect(port) && ReadBanner().back() == "<ACK>";
  }

  void Send(std::string_view bytes) {
    boost::system::error_code ec;
    boost::asio::write(socket_, boost::asio::buffer(bytes.data(), bytes.size()), ec);
  }
  void SendLine(std::string_view line) { Send(std::string(line) + "\n"); }

  // Sends `unit` over and over without reading, until max_bytes are sent or
  // the peer has taken nothing for `stall`; returns the bytes sent (the last
  // unit may be cut).
  size_t SendUntilStalled(std::string_view unit, size_t max_bytes,
                          std::chrono::milliseconds stall) {
    std::string chunk;
    while (chunk.size() < 64 * 1024) chunk += unit;
    size_t sent = 0, offset = 0;
    auto last_progress = std::chrono::steady_clock::now();
    while (sent < max_bytes && std::chrono::steady_clock::now() - last_progress < stall) {
      const ssize_t n = ::send(socket_.native_handle(), chunk.data() + offset,
                               chunk.size() - offset, MSG_DONTWAIT | MSG_NOSIGNAL);
      if (n <= 0) {
        pollfd p{socket_.native_handle(), POLLOUT, 0};
        ::poll(&p, 1, 10);
        continue;
      }
      sent += static_cast<size_t>(n);
      offset = (offset + static_cast<size_t>(n)) % chunk.size();
      last_progress = std::chrono::steady_clock::now();
    }
    return sent;
  }

  // The next event, or nullopt when none comes within timeout. After the peer
  // closes, the rest of the stream and then nullopt, with closed() true.
  std::optional<rcode::ReaderEvent> Next(
      std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (events_.empty() && !closed_) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      pollfd p{socket_.native_handle(), POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return std::nullopt;
      char buf[4096];
      boost::system::error_code ec;
      const size_t n = socket_.read_some(boost::asio::buffer(buf), ec);
      std::vector<rcode::ReaderEvent> out;
      if (ec) {
        closed_ = true;
        reader_.Close(&out);
      } else {
        reader_.Feed(std::string_view(buf, n), &out);
      }
      events_.insert(events_.end(), out.begin(), out.end());
    }
    if (events_.empty()) return std::nullopt;
    rcode::ReaderEvent e = std::move(events_.front());
    events_.pop_front();
    return e;
  }

  // The text of the next event; "<none>" on timeout, "<ACK>" etc. for control
  // bytes, so a test can compare a sequence of replies in one expectation.
  std::string NextText(std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
    const auto e = Next(timeout);
    if (!e) return "<none>";
    if (e->kind == rcode::EventKind::kControl) {
      switch (e->control) {
        case rcode::ControlByte::kAck:
          return "<ACK>";
        case rcode::ControlByte::kSyn:
          return "<SYN>";
        case rcode::ControlByte::kNak:
          return "<NAK>";
      }
    }
    return e->text;
  }

  // Reads up to and including the ACK after "<READY>"; returns the lines.
  std::vector<std::string> ReadBanner() {
    std::vector<std::string> lines;
    for (int i = 0; i < 20; ++i) {
      const std::string t = NextText();
      lines.push_back(t);
      if (t == "<ACK>" || t == "<none>") break;
    }
    return lines;
  }

  // Sends a line and returns the reply after its echo (the echo is checked).
  std::string Query(std::string_view line) {
    SendLine(line);
    const std::string echo = NextText();
    if (echo != line) return "<bad echo: " + echo + ">";
    return NextText();
  }

  // The raw bytes up to and including the first occurrence of suffix, for
  // tests of exact framing; "" on timeout. Do not mix with Next().
  std::string ReadRawUntil(std::string_view suffix,
                           std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (raw_.find(suffix) == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return "";
      pollfd p{socket_.native_handle(), POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return "";
      char buf[4096];
      boost::system::error_code ec;
      const size_t n = socket_.read_some(boost::asio::buffer(buf), ec);
      if (ec) return "";
      raw_.append(buf, n);
    }
    const size_t end = raw_.find(suffix) + suffix.size();
    std::string out = raw_.substr(0, end);
    raw_.erase(0, end);
    return out;
  }

  // Sends a statement that prints nothing when it succeeds (PLAY, SET, ...),
  // followed by a comment line as a fence. Returns "" when only the two echoes
  // came back, else the first reply in between (e.g. an ERROR line).
  std::string Command(std::string_view line) {
    SendLine(line);
    SendLine("// fence");
    const std::string echo = NextText();
    if (echo != line) return "<bad echo: " + echo + ">";
    const std::string next = NextText();
    if (next == "// fence") return "";
    for (int i = 0; i < 10 && NextText() != "// fence"; ++i) {
    }
    return next;
  }

  // Reads lines up to and including one equal to `last` and returns how many
  // start with `counted` on the way; -1 when `last` does not come in time.
  long CountUntil(std::string_view last, std::string_view counted,
                  std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    long n = 0;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      const std::optional<rcode::ReaderEvent> e = Next(left);
      if (!e) return -1;
      if (e->text == last) return n;
      if (e->text.starts_with(counted)) ++n;
    }
  }

  bool closed() const { return closed_; }

 private:
  boost::asio::io_context io_;
  boost::asio::ip::tcp::socket socket_;
  rcode::LineReader reader_;
  std::deque<rcode::ReaderEvent> events_;
  std::string raw_;
  bool closed_ = false;
};

}  // namespace aibo::testing

#endif  // AIBO_TESTS_RCODE_BRIDGE_SIM_RCODE_TEST_CLIENT_H_
