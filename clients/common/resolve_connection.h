// Which aibod a client talks to, and how: the command line's connection
// flags, the environment and the current context of clients.toml resolved
// into ConnectionOptions. Precedence, field by field: flags > environment >
// context > defaults. docs/CLIENTS.md is the user's description.
//
// With no address from any of them, the local socket is tried (the first of
// $AIBO_SOCKET and ResolveOptions::local_sockets that exists as a socket),
// then kDefaultTcpAddr.
//
// Pure function over the environment and the files; thread-safe.
#ifndef AIBO_CLIENTS_COMMON_RESOLVE_CONNECTION_H_
#define AIBO_CLIENTS_COMMON_RESOLVE_CONNECTION_H_

#include <string>
#include <vector>

#include "clients/common/connection.h"
#include "clients/common/environment.h"
#include "common/status.h"

namespace aibo::clients {

// What the command line said; empty / false: not given.
struct ConnectionFlags {
  std::string addr;
  std::string context;
  bool tls = false;
  std::string ca_file, cert, key;
  std::string token_file;
};

struct ResolveOptions {
  Getenv getenv = ProcessEnv;
  // Sockets aibod makes when installed, tried after $AIBO_SOCKET.
  std::vector<std::string> local_sockets = {"/run/aibod/aibod.sock"};
};

// INVALID_ARGUMENT for a clients.toml that does not load (clients_config.h),
// a context (--context, AIBO_CONTEXT) the file does not have, or an AIBO_TLS
// that is not a boolean; each message names the file or the variable.
StatusOr<ConnectionOptions> ResolveConnection(const ConnectionFlags& flags,
                                              const ResolveOptions& options = {});

// ResolveConnection, then Connection::Open. Errors of either; a client exits
// 2 on them (the command line or its files are wrong).
StatusOr<Connection> OpenConnection(const ConnectionFlags& flags,
                                    const ResolveOptions& options = {});

}  // namespace aibo::clients

#endif  // AIBO_CLIENTS_COMMON_RESOLVE_CONNECTION_H_
