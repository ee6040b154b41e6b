// EventHub: fans dashboard events out to subscribers, each through its own
// bounded queue. Publishing never blocks on a subscriber: when a queue is full
// its oldest event is dropped and counted, and the count travels with the next
// event that subscriber receives (Event.dropped_before).
//
// Thread-safe: Publish from the brain's strand, Subscribe/Pop/Unsubscribe from
// gRPC threads. A subscriber's `wake` callback runs on the publishing thread,
// outside the hub's lock, and must be cheap.
#ifndef AIBO_SERVER_EVENT_HUB_H_
#define AIBO_SERVER_EVENT_HUB_H_

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "aibo/v1/events.pb.h"

namespace aibo::server {

class EventHub {
 public:
  class Subscriber {
   public:
    // Moves the oldest queued event into *out, with dropped_before set.
    // False when the queue is empty; the subscriber is then woken on the next
    // publish.
    bool Pop(aibo::v1::Event* out);
    uint64_t dropped_total() const { return dropped_total_.load(); }

   private:
    friend class EventHub;
    std::mutex mu_;
    std::deque<std::shared_ptr<const aibo::v1::Event>> queue_;  // GUARDED_BY(mu_)
    uint64_t dropped_ = 0;                                      // GUARDED_BY(mu_)
    bool waiting_ = true;                                       // GUARDED_BY(mu_)
    size_t capacity_ = 0;
    bool skip_frames_ = false;
    std::function<void()> wake_;
    std::atomic<uint64_t> dropped_total_{0};
  };

  // REQUIRES: capacity >= 1.
  explicit EventHub(size_t capacity) : capacity_(capacity) {}

  // `wake` is called when an event arrives for a subscriber whose last Pop
  // found the queue empty.
  std::shared_ptr<Subscriber> Subscribe(bool skip_frames, std::function<void()> wake);
  void Unsubscribe(const std::shared_ptr<Subscriber>& subscriber);

  // Stamps seq and time and queues the event for every subscriber.
  void Publish(aibo::v1::Event event);

  size_t subscribers() const;
  uint64_t dropped_total() const { return dropped_total_.load(); }
  void set_capacity(size_t capacity);

 private:
  mutable std::mutex mu_;
  std::vector<std::shared_ptr<Subscriber>> subscribers_;  // GUARDED_BY(mu_)
  size_t capacity_;                                       // GUARDED_BY(mu_)
  uint64_t seq_ = 0;                                      // GUARDED_BY(mu_)
  std::atomic<uint64_t> dropped_total_{0};
};

}  // namespace aibo::server

#endif  // AIBO_SERVER_EVENT_HUB_H_
