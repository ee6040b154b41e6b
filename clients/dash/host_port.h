// Listen addresses and Host names: "host:port" parsing and the loopback test
// the dashboard applies to its --listen address and to every request's Host.
// Pure functions; thread-safe.
#ifndef AIBO_CLIENTS_DASH_HOST_PORT_H_
#define AIBO_CLIENTS_DASH_HOST_PORT_H_

#include <string>
#include <string_view>

#include "common/status.h"

namespace aibo::dash {

// "host:port" ([v6]:port too) -> its parts; INVALID_ARGUMENT naming what is
// wrong. `flag` names the option in messages.
struct HostPort {
  std::string host;
  int port = 0;
};
StatusOr<HostPort> ParseHostPort(std::string_view text, std::string_view flag);

// 127.0.0.0/8, ::1 and "localhost".
bool IsLoopbackHost(std::string_view host);

}  // namespace aibo::dash

#endif  // AIBO_CLIENTS_DASH_HOST_PORT_H_
