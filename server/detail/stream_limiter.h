// StreamLimiter: counts the long-lived streams (RobotLink, Teleop, Events)
// open per peer and in total, so that one peer cannot hold
// every stream the daemon is willing to keep. A peer is the client's address
// without its port (every loopback client is one peer), as gRPC names it.
//
// Thread-safe. A Slot may outlive the limiter (it holds the counts shared).
#ifndef AIBO_SERVER_DETAIL_STREAM_LIMITER_H_
#define AIBO_SERVER_DETAIL_STREAM_LIMITER_H_

#include <map>
#include <memory>
#include <string>

#include "common/mutex.h"
#include "common/status.h"
#include "common/thread_annotations.h"

namespace aibo::server::detail {

// "ipv4:127.0.0.1:4711" -> "ipv4:127.0.0.1", "ipv6:[::1]:4711" -> "ipv6:[::1]";
// anything without a port ("unix:/run/x") is returned whole.
std::string PeerHost(const std::string& grpc_peer);

class StreamLimiter {
 private:
  struct Counts {
    Mutex mu;
    std::map<std::string, int> per_peer GUARDED_BY(mu);
    int total GUARDED_BY(mu) = 0;
  };

 public:
  // One open stream; releases its place when destroyed.
  class Slot {
   public:
    Slot() = default;
    Slot(Slot&& other) noexcept;
    Slot& operator=(Slot&& other) noexcept;
    ~Slot();

   private:
    friend class StreamLimiter;
    std::shared_ptr<Counts> counts_;
    std::string peer_;
  };

  // REQUIRES: both >= 1.
  StreamLimiter(int max_per_peer, int max_total);

  // A place for a stream of `peer` (a grpc peer string), or
  // RESOURCE_EXHAUSTED naming the limit (and its config key) that is reached.
  StatusOr<Slot> Acquire(const std::string& peer);

 private:
  const int max_per_peer_;
  const int max_total_;
  std::shared_ptr<Counts> counts_ = std::make_shared<Counts>();
};

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_STREAM_LIMITER_H_
