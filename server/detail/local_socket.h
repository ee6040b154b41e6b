// The file of aibod's Unix socket (`local_socket`): what is checked before it
// is bound and what is set before it listens. Its trust is its file
// permissions (as Docker's and containerd's sockets): only the owner and the
// group may connect, so these checks decide who reaches aibod without a
// token. Thread-compatible; called at start-up and shutdown.
#ifndef AIBO_SERVER_DETAIL_LOCAL_SOCKET_H_
#define AIBO_SERVER_DETAIL_LOCAL_SOCKET_H_

#include <sys/types.h>

#include <optional>
#include <string>

#include "common/status.h"

namespace aibo::server::detail {

// Makes `path` free to bind, or says why it is not; creates nothing. A
// socket file nobody listens on (left by a killed aibod) is removed; OK.
// UNAVAILABLE naming the path when a process listens there (another aibod);
// FAILED_PRECONDITION naming the path for a file that is not a socket, and
// naming the directory when it does not exist or this process may not write
// it; INVALID_ARGUMENT when the path is too long for a socket address.
Status FreeSocketPath(const std::string& path);

// Gives the bound socket file `mode` and, when set, `group` (the owner stays
// this process's user); FAILED_PRECONDITION naming the path and why.
Status SetSocketAccess(const std::string& path, mode_t mode, std::optional<gid_t> group);

// The group `name`; NOT_FOUND naming it when the system has no such group.
StatusOr<gid_t> GroupId(const std::string& name);

// The local_socket setting without its "unix:" prefix; INVALID_ARGUMENT for
// another scheme, "unix-abstract:", or a relative path.
StatusOr<std::string> SocketPath(const std::string& local_socket);

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_LOCAL_SOCKET_H_
