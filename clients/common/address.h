// What kind of place a client's aibod address names, and whether a plain
// (unencrypted) connection may go there.
//
// Addresses are gRPC target strings as the clients take them: "unix:/path"
// or "unix:///path" (a socket on this machine), or "host:port" (optionally
// with gRPC's "dns:", "ipv4:" or "ipv6:" scheme). Plain TCP is for loopback
// only (127.0.0.0/8, ::1, localhost): anything else crosses a network and
// needs TLS, as aibod itself requires. Pure functions; thread-safe.
#ifndef AIBO_CLIENTS_COMMON_ADDRESS_H_
#define AIBO_CLIENTS_COMMON_ADDRESS_H_

#include <string>
#include <string_view>

#include "common/status.h"

namespace aibo::clients {

enum class AddressKind { kUnixSocket, kLoopbackTcp, kRemoteTcp };

// INVALID_ARGUMENT (quoting at most 64 bytes of `address`) when it is neither
// a unix: path nor host:port with a port number.
StatusOr<AddressKind> ClassifyAddress(std::string_view address);

// The socket's path for a unix: address ("unix:///run/x" -> "/run/x");
// empty for any other address.
std::string UnixSocketPath(std::string_view address);

// OK when a connection without TLS may go to `address`; otherwise
// INVALID_ARGUMENT saying that TLS is required and how to ask for it.
Status CheckPlainAllowed(std::string_view address);

}  // namespace aibo::clients

#endif  // AIBO_CLIENTS_COMMON_ADDRESS_H_
