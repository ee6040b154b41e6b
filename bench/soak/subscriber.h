// Subscriber: one of the soak's dashboards, reading Events on a thread of its
// own; the public calls are thread-safe.
#ifndef AIBO_BENCH_SOAK_SUBSCRIBER_H_
#define AIBO_BENCH_SOAK_SUBSCRIBER_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "aibo/v1/events.grpc.pb.h"
#include "bench/soak/soak_common.h"

namespace aibo::soak {

// A dashboard: counts what it receives and what the stream says it dropped,
// and checks that every gap in the sequence numbers was reported as dropped.
class Subscriber {
 public:
  Subscriber(const std::string& address, bool slow)
      : slow_(slow),
        channel_(OwnChannel(address)),
        stub_(v1::Events::NewStub(channel_)),
        stream_(stub_->Subscribe(&ctx_, v1::SubscribeRequest())),
        thread_([this] { Run(); }) {}
  ~Subscriber() { Stop(); }

  void Stop() {
    stopping_.store(true);
    ctx_.TryCancel();
    if (thread_.joinable()) thread_.join();
  }
  struct Figures {
    uint64_t received, dropped, unreported;
    bool slow;
    std::string ended;  // how the stream ended before Stop(); empty if it did not
  };
  Figures figures() {
    std::lock_guard<std::mutex> lock(mu_);
    return {received_.load(), dropped_.load(), unreported_.load(), slow_, ended_};
  }

 private:
  void Run();

  const bool slow_;
  std::atomic<bool> stopping_{false};
  std::atomic<uint64_t> received_{0}, dropped_{0}, unreported_{0};
  std::mutex mu_;
  std::string ended_;
  grpc::ClientContext ctx_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Events::Stub> stub_;
  std::unique_ptr<grpc::ClientReader<v1::Event>> stream_;
  std::thread thread_;
};

}  // namespace aibo::soak

#endif  // AIBO_BENCH_SOAK_SUBSCRIBER_H_
