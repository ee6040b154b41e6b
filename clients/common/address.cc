#include "clients/common/address.h"

#include <arpa/inet.h>

#include <charconv>

#include "common/quote.h"

namespace aibo::clients {
namespace {

bool StartsWith(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

// "dns:///h:p", "dns://authority/h:p", "ipv4:h:p" -> "h:p".
std::string_view WithoutScheme(std::string_view a) {
  for (std::string_view scheme : {"ipv4:", "ipv6:"}) {
    if (StartsWith(a, scheme)) return a.substr(scheme.size());
  }
  if (StartsWith(a, "dns:")) {
    a.remove_prefix(4);
    if (StartsWith(a, "//")) {
      const size_t slash = a.find('/', 2);
      a = slash == std::string_view::npos ? std::string_view() : a.substr(slash + 1);
    }
  }
  return a;
}

bool IsLoopbackHost(std::string_view host) {
  if (host == "localhost") return true;
  const std::string h(host);
  in_addr v4{};
  if (inet_pton(AF_INET, h.c_str(), &v4) == 1) {
    return (ntohl(v4.s_addr) >> 24) == 127;  // 127.0.0.0/8
  }
  in6_addr v6{};
  return inet_pton(AF_INET6, h.c_str(), &v6) == 1 && IN6_IS_ADDR_LOOPBACK(&v6);
}

}  // namespace

std::string UnixSocketPath(std::string_view address) {
  if (!StartsWith(address, "unix:")) return "";
  address.remove_prefix(5);
  if (StartsWith(address, "//")) address.remove_prefix(2);  // unix:///abs
  return std::string(address);
}

StatusOr<AddressKind> ClassifyAddress(std::string_view address) {
  const auto bad = [address](const std::string& why) {
    return InvalidArgumentError("aibod address " + QuoteForError(address) + " " + why +
                                "; give host:port (e.g. 127.0.0.1:50051) or "
                                "unix:/path/to/aibod.sock");
  };
  if (StartsWith(address, "unix:")) {
    if (UnixSocketPath(address).empty()) return bad("names no socket path");
    return AddressKind::kUnixSocket;
  }
  const std::string_view a = WithoutScheme(address);
  std::string_view host, port;
  if (StartsWith(a, "[")) {
    const size_t close = a.find(']');
    if (close == std::string_view::npos || a.substr(close + 1, 1) != ":") {
      return bad("is not [ipv6]:port");
    }
    host = a.substr(1, close - 1);
    port = a.substr(close + 2);
  } else {
    const size_t colon = a.rfind(':');
    if (colon == std::string_view::npos) return bad("has no port");
    host = a.substr(0, colon);
    port = a.substr(colon + 1);
  }
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (host.empty()) return bad("has no host");
  if (port.empty() || ec != std::errc() || end != port.data() + port.size() ||
      value > 65535) {
    return bad("has no port number after its last ':'");
  }
  return IsLoopbackHost(host) ? AddressKind::kLoopbackTcp : AddressKind::kRemoteTcp;
}

Status CheckPlainAllowed(std::string_view address) {
  AIBO_ASSIGN_OR_RETURN(const AddressKind kind, ClassifyAddress(address));
  if (kind != AddressKind::kRemoteTcp) return Status::Ok();
  return InvalidArgumentError(
      "aibod at " + QuoteForError(address) +
      " is not on this machine, and plain TCP is allowed only to loopback "
      "(127.0.0.0/8, ::1, localhost): TLS is required; pass --tls (with --ca-file "
      "FILE unless a system root signed aibod's certificate) or set AIBO_TLS=1");
}

}  // namespace aibo::clients
