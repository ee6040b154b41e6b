#include "bench/soak/latency_probe.h"

namespace aibo::soak {

void LatencyProbe::Run() {
  v1::Event e;
  uint64_t last_seq = 0;
  int64_t frame_us = -1;
  while (stream_->Read(&e)) {
    const int64_t now = NowMicros();
    if (e.seq() != last_seq + 1 || e.dropped_before() != 0) frame_us = -1;
    last_seq = e.seq();
    if (e.has_frame()) {
      frame_us = e.time_us();
    } else if (e.has_action()) {
      const int p = phase_.load();
      if (frame_us >= 0 && p >= 0) {
        std::lock_guard<std::mutex> lock(mu_);
        samples_[p].in_aibod_ms.push_back((e.time_us() - frame_us) / 1000.0);
        samples_[p].delivered_ms.push_back((now - frame_us) / 1000.0);
      }
      frame_us = -1;
    } else if (!e.has_state() && !e.has_reward() && !e.has_episode_end()) {
      frame_us = -1;
      if (e.has_fault()) {
        std::lock_guard<std::mutex> lock(mu_);
        auto& f = faults_[e.fault().what()];
        if (f.first++ == 0) f.second = e.fault().message();
      }
    }
  }
  (void)stream_->Finish();
}

}  // namespace aibo::soak
