#include "server/event_hub.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "server/proto_convert.h"

namespace aibo::server {

bool EventHub::Subscriber::Pop(aibo::v1::Event* out) {
  MutexLock lock(&mu_);
  if (queue_.empty()) {
    waiting_ = true;
    return false;
  }
  *out = *queue_.front().event;
  queued_bytes_ -= queue_.front().bytes;
  queue_.pop_front();
  out->set_dropped_before(dropped_);
  dropped_ = 0;
  return true;
}

bool EventHub::Subscriber::stalled() const {
  MutexLock lock(&mu_);
  return stalled_;
}

std::shared_ptr<EventHub::Subscriber> EventHub::Subscribe(bool skip_frames,
                                                          std::function<void()> wake) {
  auto s = std::make_shared<Subscriber>();
  s->skip_frames_ = skip_frames;
  s->wake_ = std::move(wake);
  s->capacity_bytes_ = capacity_bytes_;
  MutexLock lock(&mu_);
  s->capacity_ = capacity_;
  s->after_seq_ = seq_;
  subscribers_.push_back(s);
  return s;
}

void EventHub::Unsubscribe(const std::shared_ptr<Subscriber>& subscriber) {
  MutexLock lock(&mu_);
  subscribers_.erase(std::remove(subscribers_.begin(), subscribers_.end(), subscriber),
                     subscribers_.end());
}

EventHub::EventHub(size_t capacity, size_t capacity_bytes, FanOut fan_out)
    : capacity_(capacity), capacity_bytes_(capacity_bytes), fan_out_(fan_out) {
  if (fan_out_ == FanOut::kOwnThread) thread_ = std::thread([this] { Run(); });
}

EventHub::~EventHub() {
  if (!thread_.joinable()) return;
  {
    MutexLock lock(&mu_);
    stopping_ = true;
  }
  outbox_ready_.SignalAll();
  thread_.join();
}

void EventHub::Publish(aibo::v1::Event event) {
  for (;;) {
    {
      MutexLock lock(&mu_);
      // Full as a subscriber's queue is full: the fan-out thread has fallen a
      // whole queue behind, so this publisher fans out the oldest itself.
      const bool full = !outbox_.empty() &&
                        (outbox_.size() >= capacity_ || outbox_bytes_ >= capacity_bytes_);
      if (!full) {
        event.set_seq(++seq_);
        event.set_time_us(std::chrono::duration_cast<std::chrono::microseconds>(
                              std::chrono::system_clock::now().time_since_epoch())
                              .count());
        if (subscribers_.empty()) return;
        const size_t bytes = event.ByteSizeLong();
        outbox_.push_back(
            {std::make_shared<const aibo::v1::Event>(std::move(event)), bytes});
        outbox_bytes_ += bytes;
        break;
      }
    }
    FanOutNext();
  }
  if (fan_out_ == FanOut::kOwnThread) {
    outbox_ready_.Signal();
  } else {
    while (FanOutNext()) {
    }
  }
}

void EventHub::Run() {
  for (;;) {
    {
      MutexLock lock(&mu_);
      outbox_ready_.Wait(
          &mu_, [this]() REQUIRES(mu_) { return stopping_ || !outbox_.empty(); });
      if (stopping_) return;
    }
    while (FanOutNext()) {
    }
  }
}

bool EventHub::FanOutNext() {
  std::vector<std::shared_ptr<Subscriber>> woken;
  {
    MutexLock fan_lock(&fan_mu_);
    Subscriber::Queued next;
    std::vector<std::shared_ptr<Subscriber>> targets;
    {
      MutexLock lock(&mu_);
      if (outbox_.empty()) return false;
      next = std::move(outbox_.front());
      outbox_.pop_front();
      outbox_bytes_ -= next.bytes;
      targets = subscribers_;
    }
    const bool is_frame = next.event->has_frame();
    std::vector<std::shared_ptr<Subscriber>> stalled;
    for (const auto& s : targets) {
      if ((is_frame && s->skip_frames_) || next.event->seq() <= s->after_seq_) continue;
      bool wake = false;
      {
        MutexLock lock(&s->mu_);
        if (s->stalled_) continue;
        uint64_t dropped = 0;
        while (!s->queue_.empty() &&
               (s->queue_.size() >= s->capacity_ ||
                s->queued_bytes_ + next.bytes > s->capacity_bytes_)) {
          s->queued_bytes_ -= s->queue_.front().bytes;
          s->queue_.pop_front();
          ++dropped;
        }
        s->dropped_ += dropped;
        s->dropped_total_.fetch_add(dropped);
        dropped_total_.fetch_add(dropped);
        if (s->dropped_ >= s->capacity_) {
          // Nothing taken while a whole queue went by: it has stopped reading.
          s->stalled_ = true;
          std::deque<Subscriber::Queued>().swap(s->queue_);
          s->queued_bytes_ = 0;
          stalled.push_back(s);
          wake = true;
        } else {
          s->queue_.push_back(next);
          s->queued_bytes_ += next.bytes;
          wake = s->waiting_;
          s->waiting_ = false;
        }
      }
      if (wake && s->wake_) woken.push_back(s);
    }
    if (!stalled.empty()) {
      stalled_total_.fetch_add(stalled.size());
      MutexLock lock(&mu_);
      for (const auto& s : stalled) {
        subscribers_.erase(std::remove(subscribers_.begin(), subscribers_.end(), s),
                           subscribers_.end());
      }
    }
  }
  // Outside the locks: a wake starts a write, which may complete (and run
  // the stream's callbacks) at once.
  for (const auto& s : woken) s->wake_();
  return true;
}

void EventHub::Publish(BrainEvent event) { Publish(ToProto(event)); }

size_t EventHub::subscribers() const {
  MutexLock lock(&mu_);
  return subscribers_.size();
}

size_t EventHub::unsent() const {
  MutexLock lock(&mu_);
  return outbox_.size();
}

void EventHub::set_capacity(size_t capacity) {
  MutexLock lock(&mu_);
  capacity_ = std::max<size_t>(1, capacity);
}

}  // namespace aibo::server
