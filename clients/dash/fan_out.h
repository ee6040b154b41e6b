// FanOut: hands every published message to every subscriber, each through its
// own bounded queue. Publishing never waits for a subscriber: when a queue is
// full its oldest message is dropped and counted, and the count is reported
// with the next message that subscriber takes. A slow browser tab therefore
// loses its own oldest messages and never slows the others.
//
// Thread-safe: Publish, Subscribe and Unsubscribe from any thread; each
// Subscriber is drained by one consumer. A subscriber's `wake` runs on the
// publishing thread, outside FanOut's lock, and must be cheap (post a task).
#ifndef AIBO_CLIENTS_DASH_FAN_OUT_H_
#define AIBO_CLIENTS_DASH_FAN_OUT_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/mutex.h"

namespace aibo::dash {

class FanOut {
 public:
  using Message = std::shared_ptr<const std::string>;

  class Subscriber {
   public:
    // Moves the oldest queued message into *out and the number of messages
    // dropped just before it into *dropped_before. False when the queue is
    // empty; `wake` is then called on the next message that arrives.
    bool Pop(Message* out, uint64_t* dropped_before);
    uint64_t dropped_total() const;
    size_t queued() const;

   private:
    friend class FanOut;
    Subscriber(size_t capacity, std::function<void()> wake)
        : capacity_(capacity), wake_(std::move(wake)) {}
    // True when the consumer must be woken.
    bool Push(const Message& m);

    mutable Mutex mu_;
    std::deque<Message> queue_ GUARDED_BY(mu_);
    uint64_t dropped_ GUARDED_BY(mu_) = 0;  // since the last Pop
    uint64_t dropped_total_ GUARDED_BY(mu_) = 0;
    bool waiting_ GUARDED_BY(mu_) = true;  // the last Pop found it empty
    const size_t capacity_;
    const std::function<void()> wake_;
  };

  // REQUIRES: capacity >= 1. `wake` may be empty (the consumer polls).
  std::shared_ptr<Subscriber> Subscribe(size_t capacity, std::function<void()> wake);
  // Idempotent; a message being published concurrently may still arrive.
  void Unsubscribe(const std::shared_ptr<Subscriber>& subscriber);

  // Queues `message` for every subscriber.
  void Publish(std::string message);

  size_t subscribers() const;

 private:
  mutable Mutex mu_;
  std::vector<std::shared_ptr<Subscriber>> subscribers_ GUARDED_BY(mu_);
};

}  // namespace aibo::dash

#endif  // AIBO_CLIENTS_DASH_FAN_OUT_H_
