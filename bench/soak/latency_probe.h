// LatencyProbe: the soak's measuring Events subscriber. Its reader thread
// stamps what it reads; the public calls are thread-safe.
#ifndef AIBO_BENCH_SOAK_LATENCY_PROBE_H_
#define AIBO_BENCH_SOAK_LATENCY_PROBE_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "aibo/v1/events.grpc.pb.h"
#include "bench/soak/soak_common.h"

namespace aibo::soak {

// The measuring subscriber: frame -> command as aibod's events show it. For a
// command chosen in the handling of a frame (the frame's event, then only its
// StateChanged, RewardGiven or EpisodeEnded, then the ActionChosen, with no
// sequence gap), two figures: from the frame's event stamp (aibod taking the
// frame in) to the ActionChosen's stamp (the command sent: Brain::Dispatch
// sends it before it publishes the event), and to the ActionChosen reaching
// this subscriber. Both clocks are this machine's system clock.
class LatencyProbe {
 public:
  struct Samples {
    std::vector<double> in_aibod_ms, delivered_ms;
  };
  explicit LatencyProbe(std::shared_ptr<grpc::Channel> channel)
      : stub_(v1::Events::NewStub(std::move(channel))),
        stream_(stub_->Subscribe(&ctx_, v1::SubscribeRequest())),
        thread_([this] { Run(); }) {}
  ~LatencyProbe() { Stop(); }

  // Samples go to phase `p` (0 idle, 1 soak); -1 keeps none.
  void SetPhase(int p) { phase_.store(p); }
  void Stop() {
    ctx_.TryCancel();
    if (thread_.joinable()) thread_.join();
  }
  Samples Take(int phase) {
    std::lock_guard<std::mutex> lock(mu_);
    return samples_[phase];
  }
  // Faults aibod published, by kind, with the first message of each.
  std::map<std::string, std::pair<int, std::string>> Faults() {
    std::lock_guard<std::mutex> lock(mu_);
    return faults_;
  }

 private:
  void Run();

  grpc::ClientContext ctx_;
  std::unique_ptr<v1::Events::Stub> stub_;
  std::unique_ptr<grpc::ClientReader<v1::Event>> stream_;
  std::atomic<int> phase_{-1};
  std::mutex mu_;
  Samples samples_[2];
  std::map<std::string, std::pair<int, std::string>> faults_;
  std::thread thread_;  // last: starts once the members above exist
};

}  // namespace aibo::soak

#endif  // AIBO_BENCH_SOAK_LATENCY_PROBE_H_
