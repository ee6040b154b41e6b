// EventHub: fans dashboard events out to subscribers, each through its own
// queue, bounded by a count and by bytes. Publishing never blocks on a
// subscriber: when a queue is full its oldest events are dropped and counted,
// and the count travels with the next event that subscriber receives
// (Event.dropped_before). A subscriber that takes nothing while a whole
// queue's worth (`capacity` events) is dropped has stopped reading: it is
// stalled (its queue freed, no more events for it, woken once so that its
// stream can end) and counted in stalled_total().
//
// Events are shared between the queues, so subscribers that lag together hold
// one copy of each event.
//
// With FanOut::kOwnThread (aibod's), Publish only stamps the event and puts it
// in the hub's outbox; the hub's own thread moves it into the subscribers'
// queues and runs their wake callbacks, which start their writes. So the
// publisher, the brain's strand, does the same work for 0 or 1,000
// subscribers, and a frame's command does not wait for 50 writes of its
// events. The outbox is bounded as a subscriber's queue is (count and bytes):
// a publisher that finds it full fans its oldest event out itself, so a
// fan-out thread that falls behind costs the publisher time, never memory, and
// nothing is lost that a subscriber's own bound would not drop. With
// FanOut::kOnPublisher, Publish fans out before it returns (for tests that
// read a subscriber's queue right after publishing).
//
// Thread-safe: Publish from the brain's strand, Subscribe/Pop/Unsubscribe from
// gRPC threads. A subscriber's `wake` callback runs outside the hub's locks, on
// the fan-out thread (or on the publisher's, see above), and must be cheap and
// thread-safe.
#ifndef AIBO_SERVER_EVENT_HUB_H_
#define AIBO_SERVER_EVENT_HUB_H_

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "aibo/v1/events.pb.h"
#include "common/mutex.h"
#include "common/thread_annotations.h"
#include "server/brain_types.h"

namespace aibo::server {

class EventHub final : public EventPublisher {
 public:
  class Subscriber {
   public:
    // Moves the oldest queued event into *out, with dropped_before set.
    // False when the queue is empty; the subscriber is then woken on the next
    // publish.
    bool Pop(aibo::v1::Event* out) EXCLUDES(mu_);
    uint64_t dropped_total() const { return dropped_total_.load(); }
    // True once the subscriber stopped reading (see above); Pop then finds
    // nothing.
    bool stalled() const EXCLUDES(mu_);

   private:
    friend class EventHub;
    struct Queued {
      std::shared_ptr<const aibo::v1::Event> event;
      size_t bytes;  // its serialized size
    };
    mutable Mutex mu_;
    std::deque<Queued> queue_ GUARDED_BY(mu_);
    size_t queued_bytes_ GUARDED_BY(mu_) = 0;
    uint64_t dropped_ GUARDED_BY(mu_) = 0;  // since the last Pop
    bool waiting_ GUARDED_BY(mu_) = true;
    bool stalled_ GUARDED_BY(mu_) = false;
    // Set by Subscribe before the subscriber is shared; read-only after.
    size_t capacity_ = 0;
    size_t capacity_bytes_ = 0;
    bool skip_frames_ = false;
    // The last sequence number published before it subscribed: events still in
    // the outbox then are not for it.
    uint64_t after_seq_ = 0;
    std::function<void()> wake_;
    std::atomic<uint64_t> dropped_total_{0};
  };

  // Where events are moved into the subscribers' queues (see above).
  enum class FanOut { kOnPublisher, kOwnThread };

  // REQUIRES: capacity >= 1. capacity_bytes bounds the serialized size of a
  // subscriber's queue (an event larger than it is queued alone).
  explicit EventHub(size_t capacity, size_t capacity_bytes = 1 << 20,
                    FanOut fan_out = FanOut::kOnPublisher);
  // Stops the fan-out thread; events it has not fanned out are dropped.
  ~EventHub();
  EventHub(const EventHub&) = delete;
  EventHub& operator=(const EventHub&) = delete;

  // `wake` is called when an event arrives for a subscriber whose last Pop
  // found the queue empty.
  std::shared_ptr<Subscriber> Subscribe(bool skip_frames, std::function<void()> wake)
      EXCLUDES(mu_);
  void Unsubscribe(const std::shared_ptr<Subscriber>& subscriber) EXCLUDES(mu_);

  // Stamps seq and time and queues the event for every subscriber (with
  // kOwnThread, soon after it returns).
  void Publish(aibo::v1::Event event) EXCLUDES(fan_mu_, mu_);
  // The brain's event, as its aibo.v1 Event.
  void Publish(BrainEvent event) override EXCLUDES(fan_mu_, mu_);

  size_t subscribers() const EXCLUDES(mu_);
  // Events published and not yet moved into the subscribers' queues (with
  // kOwnThread): at most `capacity`, or `capacity_bytes` and one event.
  size_t unsent() const EXCLUDES(mu_);
  uint64_t dropped_total() const { return dropped_total_.load(); }
  uint64_t stalled_total() const { return stalled_total_.load(); }
  // For subscribers that come later.
  void set_capacity(size_t capacity) EXCLUDES(mu_);

 private:
  // Moves the outbox's oldest event into every subscriber's queue and wakes
  // those that wait for one; false when the outbox was empty.
  bool FanOutNext() EXCLUDES(fan_mu_, mu_);
  // The fan-out thread: FanOutNext until the outbox is empty, then waits.
  void Run() EXCLUDES(fan_mu_, mu_);

  // Held while an event goes from the outbox into the queues, so that every
  // queue takes events in the order of their sequence numbers.
  Mutex fan_mu_ ACQUIRED_BEFORE(mu_);
  mutable Mutex mu_;
  CondVar outbox_ready_;
  std::vector<std::shared_ptr<Subscriber>> subscribers_ GUARDED_BY(mu_);
  size_t capacity_ GUARDED_BY(mu_);
  const size_t capacity_bytes_;
  const FanOut fan_out_;
  uint64_t seq_ GUARDED_BY(mu_) = 0;
  std::deque<Subscriber::Queued> outbox_ GUARDED_BY(mu_);
  size_t outbox_bytes_ GUARDED_BY(mu_) = 0;
  bool stopping_ GUARDED_BY(mu_) = false;
  std::atomic<uint64_t> dropped_total_{0};
  std::atomic<uint64_t> stalled_total_{0};
  std::thread thread_;  // kOwnThread's; started last, joined first
};

}  // namespace aibo::server

#endif  // AIBO_SERVER_EVENT_HUB_H_
