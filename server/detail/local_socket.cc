#include "server/detail/local_socket.h"

#include <grp.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>

#include "common/quote.h"

namespace aibo::server::detail {
namespace {

std::string Quoted(const std::string& s) { return "'" + QuoteForError(s) + "'"; }

std::string Errno(int err) { return std::strerror(err); }

// True when a process accepts connections on the socket file `path`.
bool SomeoneListens(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.data(), path.size());
  const bool connected =
      ::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0;
  ::close(fd);
  return connected;
}

}  // namespace

StatusOr<std::string> SocketPath(const std::string& local_socket) {
  constexpr std::string_view kScheme = "unix:";
  if (local_socket.rfind(kScheme, 0) != 0 ||
      local_socket.rfind("unix-abstract:", 0) == 0) {
    return InvalidArgumentError("local_socket: expected unix:/absolute/path, got " +
                                Quoted(local_socket));
  }
  std::string path = local_socket.substr(kScheme.size());
  // gRPC's clients also accept unix:///path.
  if (path.rfind("//", 0) == 0) path = path.substr(2);
  if (path.empty() || path.front() != '/') {
    return InvalidArgumentError("local_socket: the path must be absolute, got " +
                                Quoted(local_socket));
  }
  return path;
}

Status FreeSocketPath(const std::string& path) {
  if (path.size() >= sizeof(sockaddr_un{}.sun_path)) {
    return InvalidArgumentError("local_socket: " + Quoted(path) + " is longer than the " +
                                std::to_string(sizeof(sockaddr_un{}.sun_path) - 1) +
                                " bytes a socket path may have");
  }
  const std::string dir = std::filesystem::path(path).parent_path().string();
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    return FailedPreconditionError("local_socket: the directory " + Quoted(dir) + " of " +
                                   Quoted(path) + " does not exist");
  }
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    return FailedPreconditionError(
        "local_socket: cannot create " + Quoted(path) + ": the directory " + Quoted(dir) +
        " is not writable by this user (" + Errno(errno) + ")");
  }
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return Status::Ok();
    return FailedPreconditionError("local_socket: cannot inspect " + Quoted(path) + ": " +
                                   Errno(errno));
  }
  if (!S_ISSOCK(st.st_mode)) {
    return FailedPreconditionError("local_socket: " + Quoted(path) +
                                   " exists and is not a socket; remove it or set "
                                   "another local_socket");
  }
  if (SomeoneListens(path)) {
    return UnavailableError("local_socket: cannot listen on " + Quoted(path) +
                            ": another process (an aibod?) is listening there");
  }
  if (::unlink(path.c_str()) != 0) {
    return FailedPreconditionError("local_socket: cannot remove the stale socket " +
                                   Quoted(path) + ": " + Errno(errno));
  }
  spdlog::info("local_socket: removed the stale socket {} (nobody listened on it)", path);
  return Status::Ok();
}

Status SetSocketAccess(const std::string& path, mode_t mode, std::optional<gid_t> group) {
  if (group.has_value() && ::chown(path.c_str(), static_cast<uid_t>(-1), *group) != 0) {
    return FailedPreconditionError("local_socket_group: cannot give " + Quoted(path) +
                                   " group " + std::to_string(*group) + ": " +
                                   Errno(errno));
  }
  if (::chmod(path.c_str(), mode) != 0) {
    return FailedPreconditionError("local_socket_mode: cannot set the mode of " +
                                   Quoted(path) + ": " + Errno(errno));
  }
  return Status::Ok();
}

StatusOr<gid_t> GroupId(const std::string& name) {
  std::vector<char> buf(16 * 1024);
  group entry{};
  group* found = nullptr;
  const int err = ::getgrnam_r(name.c_str(), &entry, buf.data(), buf.size(), &found);
  if (err != 0 || found == nullptr) {
    return NotFoundError("local_socket_group: there is no group " + Quoted(name) +
                         " on this system");
  }
  return found->gr_gid;
}

}  // namespace aibo::server::detail
