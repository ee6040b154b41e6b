// ResolveListen: a "host:port" listen address (aibod's `listen`, its
// `metrics_listen`) as the endpoints to bind. Thread-safe.
#ifndef AIBO_SERVER_DETAIL_LISTEN_ADDRESS_H_
#define AIBO_SERVER_DETAIL_LISTEN_ADDRESS_H_

#include <string>
#include <utility>
#include <vector>

// After <utility>, which boost/asio/awaitable.hpp needs and does not include.
// clang-format off
#include <boost/asio.hpp>
// clang-format on

#include "common/status.h"

namespace aibo::server::detail {

// Every distinct endpoint `address` resolves to (host a name or an address,
// "[v6]" allowed; port numeric). INVALID_ARGUMENT naming `field` and quoting
// at most 64 bytes of the address when it has no port or does not resolve.
StatusOr<std::vector<boost::asio::ip::tcp::endpoint>> ResolveListen(
    const std::string& field, const std::string& address);

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_LISTEN_ADDRESS_H_
