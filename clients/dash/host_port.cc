#include "clients/dash/host_port.h"

#include <boost/asio/ip/address.hpp>
#include <charconv>

namespace aibo::dash {

StatusOr<HostPort> ParseHostPort(std::string_view text, std::string_view flag) {
  const std::string f(flag);
  const auto colon = text.rfind(':');
  if (colon == std::string_view::npos || colon == 0) {
    return InvalidArgumentError(f + ": expected HOST:PORT (e.g. 127.0.0.1:8080), got '" +
                                std::string(text) + "'");
  }
  HostPort hp;
  std::string_view host = text.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  hp.host = std::string(host);
  const std::string_view port = text.substr(colon + 1);
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), hp.port);
  if (ec != std::errc() || end != port.data() + port.size() || hp.port < 0 ||
      hp.port > 65535) {
    return InvalidArgumentError(f + ": port '" + std::string(port) + "' in '" +
                                std::string(text) + "' is not a number 0..65535");
  }
  return hp;
}

bool IsLoopbackHost(std::string_view host) {
  if (host == "localhost") return true;
  boost::system::error_code ec;
  const auto ip = boost::asio::ip::make_address(std::string(host), ec);
  return !ec && ip.is_loopback();
}

}  // namespace aibo::dash
