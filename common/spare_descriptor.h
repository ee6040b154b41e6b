// SpareDescriptor: one file descriptor an accept loop holds in reserve
// (common/guarded_acceptor.h, the loop of every server here, uses it). When
// the process runs out of descriptors (EMFILE, or ENFILE system-wide) a
// listening socket keeps reporting its pending connection and accept() keeps
// failing: the loop spins and the client hangs unanswered. Giving the spare
// up lets the loop take that connection off the backlog, tell it why and
// close it, then take the spare back.
//
// Thread-safety: one owner (the accept loop's thread).
#ifndef AIBO_COMMON_SPARE_DESCRIPTOR_H_
#define AIBO_COMMON_SPARE_DESCRIPTOR_H_

#include <string_view>

namespace aibo {

// Writes what the socket fd takes at once, never blocking or raising SIGPIPE:
// a last word before a close.
void SendIfRoom(int fd, std::string_view bytes);

class SpareDescriptor {
 public:
  // Reserves a descriptor (/dev/null, close-on-exec); see held().
  SpareDescriptor();
  ~SpareDescriptor();

  SpareDescriptor(const SpareDescriptor&) = delete;
  SpareDescriptor& operator=(const SpareDescriptor&) = delete;

  // True while a descriptor is in reserve.
  bool held() const { return fd_ >= 0; }

  // Reserves one again if none is held (another thread may have taken the
  // one ShedOne freed). Returns held().
  bool Reserve();

  // Frees the spare, accepts one pending connection on listen_fd without
  // blocking, writes farewell to it if the socket has room, closes it and
  // reserves the spare again. Returns false (nothing shed) when no spare was
  // held or nothing could be accepted.
  bool ShedOne(int listen_fd, std::string_view farewell);

 private:
  int fd_ = -1;
};

}  // namespace aibo

#endif  // AIBO_COMMON_SPARE_DESCRIPTOR_H_
