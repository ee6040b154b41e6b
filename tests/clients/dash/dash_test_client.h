// What the dashboard's tests talk to it with: one HTTP request on a fresh
// connection, raw sockets for floods, and the aibo-dash binary started on a
// free port.
#ifndef AIBO_TESTS_CLIENTS_DASH_DASH_TEST_CLIENT_H_
#define AIBO_TESTS_CLIENTS_DASH_DASH_TEST_CLIENT_H_

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "common/child_process.h"

namespace aibo::dash {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;

struct Reply {
  int status = 0;
  std::string content_type;
  std::string allow;
  std::string body;
  nlohmann::json Json() const {
    return nlohmann::json::parse(body, nullptr, /*allow_exceptions=*/false);
  }
};

// One request on a fresh connection; status 0 when the server does not
// answer within 10 s (so a broken server fails the test instead of hanging it).
inline Reply Http(int port, http::verb verb, const std::string& target,
                  const std::string& body = "",
                  const std::map<std::string, std::string>& headers = {},
                  const std::string& host = "") {
  asio::io_context io;
  beast::tcp_stream stream(io);
  http::request<http::string_body> req{verb, target, 11};
  req.set(http::field::host, host.empty() ? "127.0.0.1:" + std::to_string(port) : host);
  for (const auto& [k, v] : headers) req.set(k, v);
  req.body() = body;
  req.prepare_payload();
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  Reply reply;
  const auto timeout = std::chrono::seconds(10);
  stream.expires_after(timeout);
  stream.async_connect(
      {asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)},
      [&](beast::error_code ec) {
        if (ec) return;
        stream.expires_after(timeout);
        http::async_write(stream, req, [&](beast::error_code ec, size_t) {
          if (ec) return;
          stream.expires_after(timeout);
          http::async_read(stream, buffer, res, [&](beast::error_code ec, size_t) {
            if (ec) return;
            reply = {static_cast<int>(res.result_int()),
                     std::string(res[http::field::content_type]),
                     std::string(res[http::field::allow]), res.body()};
          });
        });
      });
  io.run();
  return reply;
}

// A TCP connection to 127.0.0.1:port that sends nothing (-1 when it cannot
// connect); the caller closes it.
inline int ConnectRaw(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// What fd receives until the peer closes or `timeout` passes; `closed` says
// which.
inline std::string ReadUntilClosed(int fd, std::chrono::milliseconds timeout,
                                   bool* closed) {
  std::string out;
  *closed = false;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  char buf[4096];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return out;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) != 1) continue;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) {
      *closed = true;
      return out;
    }
    out.append(buf, static_cast<size_t>(n));
  }
}

// Starts the aibo-dash binary on a free loopback port with no aibod behind it
// (--addr 127.0.0.1:1) and `extra` flags; its port, or 0 when it did not
// start within 5 s. The port file goes in `dir`.
inline int StartDashBinary(const std::string& binary, const std::string& dir,
                           const std::vector<std::string>& extra,
                           StatusOr<std::unique_ptr<ChildProcess>>* dash) {
  const std::string port_file = dir + "/port";
  ChildOptions o;
  o.args = {"--listen", "127.0.0.1:0", "--port-file", port_file, "--addr", "127.0.0.1:1"};
  o.args.insert(o.args.end(), extra.begin(), extra.end());
  *dash = ChildProcess::Start(binary, o);
  if (!dash->ok()) return 0;
  int port = 0;
  for (int i = 0; i < 200 && port == 0; ++i) {
    std::ifstream in(port_file);
    in >> port;
    if (port == 0) std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  return port;
}

}  // namespace aibo::dash

#endif  // AIBO_TESTS_CLIENTS_DASH_DASH_TEST_CLIENT_H_
