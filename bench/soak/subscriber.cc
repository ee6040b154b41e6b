#include "bench/soak/subscriber.h"

namespace aibo::soak {

void Subscriber::Run() {
  v1::Event e;
  uint64_t last = 0;
  while (stream_->Read(&e)) {
    received_.fetch_add(1);
    dropped_.fetch_add(e.dropped_before());
    if (last != 0 && e.seq() != last + 1 + e.dropped_before()) unreported_.fetch_add(1);
    last = e.seq();
    if (slow_) std::this_thread::sleep_for(milliseconds(100));
  }
  const grpc::Status s = stream_->Finish();
  if (!stopping_.load()) {
    std::lock_guard<std::mutex> lock(mu_);
    ended_ = std::to_string(s.error_code()) + " " + s.error_message();
  }
}

}  // namespace aibo::soak
