#include "common/spare_descriptor.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

namespace aibo {

void SendIfRoom(int fd, std::string_view bytes) {
  (void)::send(fd, bytes.data(), bytes.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
}

SpareDescriptor::SpareDescriptor() { Reserve(); }

SpareDescriptor::~SpareDescriptor() {
  if (fd_ >= 0) ::close(fd_);
}

bool SpareDescriptor::Reserve() {
  if (fd_ < 0) fd_ = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  return held();
}

bool SpareDescriptor::ShedOne(int listen_fd, std::string_view farewell) {
  if (fd_ < 0) return false;
  ::close(fd_);
  fd_ = -1;
  bool shed = false;
  pollfd p{listen_fd, POLLIN, 0};
  if (::poll(&p, 1, 0) == 1 && (p.revents & POLLIN) != 0) {
    const int conn = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (conn >= 0) {
      SendIfRoom(conn, farewell);
      ::close(conn);
      shed = true;
    }
  }
  Reserve();
  return shed;
}

}  // namespace aibo
