#include "server/detail/listen_address.h"

#include <algorithm>

#include "common/quote.h"

namespace aibo::server::detail {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;

StatusOr<std::vector<tcp::endpoint>> ResolveListen(const std::string& field,
                                                   const std::string& address) {
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon + 1 == address.size()) {
    return InvalidArgumentError(field + ": expected host:port, got " + "'" +
                                QuoteForError(address) + "'");
  }
  std::string host = address.substr(0, colon);
  const std::string port = address.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  asio::io_context io;
  tcp::resolver resolver(io);
  boost::system::error_code ec;
  const auto results = resolver.resolve(
      host, port, tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec || results.empty()) {
    return InvalidArgumentError(field + ": cannot resolve " + "'" +
                                QuoteForError(address) + "'" + ": " + ec.message());
  }
  std::vector<tcp::endpoint> out;
  for (const auto& r : results) {
    if (std::find(out.begin(), out.end(), r.endpoint()) == out.end()) {
      out.push_back(r.endpoint());
    }
  }
  return out;
}

}  // namespace aibo::server::detail
