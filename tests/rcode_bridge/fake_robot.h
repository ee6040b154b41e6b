// FakeRobot: a misbehaving robot for tests of the bridge's R-CODE client and
// of rcode-bridge itself. It accepts one connection on 127.0.0.1 (an
// ephemeral port) and runs a script on it in a thread of its own.
// Thread-safety: port() from any thread; the script owns the socket.
#ifndef AIBO_TESTS_RCODE_BRIDGE_FAKE_ROBOT_H_
#define AIBO_TESTS_RCODE_BRIDGE_FAKE_ROBOT_H_

#include <boost/asio.hpp>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <thread>

namespace aibo::testing {

class FakeRobot {
 public:
  using tcp = boost::asio::ip::tcp;
  using Script = std::function<void(tcp::socket&)>;
  explicit FakeRobot(Script script)
      : acceptor_(io_, tcp::endpoint(boost::asio::ip::make_address_v4("127.0.0.1"), 0)) {
    port_ = acceptor_.local_endpoint().port();
    thread_ = std::thread([this, script = std::move(script)] {
      tcp::socket socket(io_);
      boost::system::error_code ec;
      acceptor_.accept(socket, ec);
      if (ec) return;
      script(socket);
      socket.close(ec);
    });
  }
  ~FakeRobot() {
    boost::system::error_code ec;
    acceptor_.close(ec);
    thread_.join();
  }
  uint16_t port() const { return port_; }

  static void Write(tcp::socket& s, std::string_view bytes) {
    boost::system::error_code ec;
    boost::asio::write(s, boost::asio::buffer(bytes.data(), bytes.size()), ec);
  }
  // The next line from the client (without LF); "" when it closed.
  static std::string ReadLine(tcp::socket& s, boost::asio::streambuf& buf) {
    boost::system::error_code ec;
    const size_t n = boost::asio::read_until(s, buf, '\n', ec);
    if (ec) return "";
    std::string line(boost::asio::buffers_begin(buf.data()),
                     boost::asio::buffers_begin(buf.data()) + static_cast<long>(n) - 1);
    buf.consume(n);
    return line;
  }
  // Blocks until the client closes.
  static void WaitForClose(tcp::socket& s, boost::asio::streambuf& buf) {
    while (!ReadLine(s, buf).empty()) {
    }
  }

 private:
  boost::asio::io_context io_;
  tcp::acceptor acceptor_;
  uint16_t port_ = 0;
  std::thread thread_;
};

}  // namespace aibo::testing

#endif  // AIBO_TESTS_RCODE_BRIDGE_FAKE_ROBOT_H_
