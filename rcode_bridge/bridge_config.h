// rcode-bridge's settings, from its flags and from the TOML file its --config
// names (one file per robot: /etc/aibo-learn/robots/aibo1.toml for the unit
// rcode-bridge@aibo1). The file stands for the command line: each flag given
// overrides the file's value, field by field, and the connection keys count as
// their flags do in resolve_connection.h (so they win over AIBO_ADDR & co.).
//
// File format (every key optional; relative paths are relative to the file):
//   robot = "192.168.0.21:21002"           # the robot's R-CODE HOST:PORT
//   actions = "../actions-ers210.toml"     # the action map
//   frame_rate = 10.0                      # idle sensor frames per second
//   action_timeout_ms = 10000              # upper bound for one action
//   wait_poll_ms = 50                      # how often Wait is read
//   [aibod]                                # as --addr, --context, --tls, ...
//   addr = "unix:/run/aibod/aibod.sock"   context = ""   tls = false
//   ca_file = ""   cert = ""   key = ""   token_file = ""
//
// Thread-safety: pure functions over caller-owned values.
#ifndef AIBO_RCODE_BRIDGE_BRIDGE_CONFIG_H_
#define AIBO_RCODE_BRIDGE_BRIDGE_CONFIG_H_

#include <cstdint>
#include <string>
#include <string_view>

#include "clients/common/resolve_connection.h"
#include "common/status.h"

namespace aibo::rcode {

struct BridgeSettings {
  std::string robot = "127.0.0.1:21002";
  clients::ConnectionFlags aibod;
  std::string actions = "deploy/actions-ers210.toml";
  double frame_rate = 10.0;
  int64_t action_timeout_ms = 10000;
  int64_t wait_poll_ms = 50;
};

// "host:port" -> host and port. INVALID_ARGUMENT quoting the text otherwise.
Status ParseHostPort(std::string_view text, std::string* host, uint16_t* port);

// Overwrites the fields of *settings that the file sets. NOT_FOUND when the
// file cannot be read; INVALID_ARGUMENT naming the file, the line and the key
// for a syntax error, an unknown key, a value of the wrong type or range, or a
// robot that is not HOST:PORT. *settings is left as it was on error.
Status LoadBridgeConfig(const std::string& path, BridgeSettings* settings);

// The connection flags the command line gave (non-empty, or tls set) put
// over `file`'s.
clients::ConnectionFlags OverrideConnection(const clients::ConnectionFlags& file,
                                            const clients::ConnectionFlags& flags);

}  // namespace aibo::rcode

#endif  // AIBO_RCODE_BRIDGE_BRIDGE_CONFIG_H_
