#include "server/detail/stream_limiter.h"

#include <utility>

namespace aibo::server::detail {

std::string PeerHost(const std::string& grpc_peer) {
  if (grpc_peer.rfind("ipv4:", 0) != 0 && grpc_peer.rfind("ipv6:", 0) != 0) {
    return grpc_peer;
  }
  const size_t colon = grpc_peer.rfind(':');
  if (colon == std::string::npos || colon < 5) return grpc_peer;
  return grpc_peer.substr(0, colon);
}

StreamLimiter::Slot::Slot(Slot&& other) noexcept
    : counts_(std::move(other.counts_)), peer_(std::move(other.peer_)) {
  other.counts_.reset();
}

StreamLimiter::Slot& StreamLimiter::Slot::operator=(Slot&& other) noexcept {
  if (this != &other) {
    Slot old(std::move(*this));
    counts_ = std::move(other.counts_);
    peer_ = std::move(other.peer_);
    other.counts_.reset();
  }
  return *this;
}

StreamLimiter::Slot::~Slot() {
  if (counts_ == nullptr) return;
  MutexLock lock(&counts_->mu);
  --counts_->total;
  auto it = counts_->per_peer.find(peer_);
  if (it != counts_->per_peer.end() && --it->second <= 0) counts_->per_peer.erase(it);
}

StreamLimiter::StreamLimiter(int max_per_peer, int max_total)
    : max_per_peer_(max_per_peer), max_total_(max_total) {}

StatusOr<StreamLimiter::Slot> StreamLimiter::Acquire(const std::string& peer) {
  const std::string host = PeerHost(peer);
  MutexLock lock(&counts_->mu);
  if (counts_->total >= max_total_) {
    return ResourceExhaustedError("aibod holds " + std::to_string(counts_->total) +
                                  " streams, its limit (limits.max_streams)");
  }
  int& mine = counts_->per_peer[host];
  if (mine >= max_per_peer_) {
    return ResourceExhaustedError(
        "this client's address holds " + std::to_string(mine) +
        " streams, the limit per peer (limits.max_streams_per_peer)");
  }
  ++mine;
  ++counts_->total;
  Slot slot;
  slot.counts_ = counts_;
  slot.peer_ = host;
  return slot;
}

}  // namespace aibo::server::detail
