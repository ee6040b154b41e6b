#include "server/event_hub.h"

#include <algorithm>
#include <chrono>

#include "server/proto_convert.h"

namespace aibo::server {

bool EventHub::Subscriber::Pop(aibo::v1::Event* out) {
  MutexLock lock(&mu_);
  if (queue_.empty()) {
    waiting_ = true;
    return false;
  }
  *out = *queue_.front();
  queue_.pop_front();
  out->set_dropped_before(dropped_);
  dropped_ = 0;
  return true;
}

std::shared_ptr<EventHub::Subscriber> EventHub::Subscribe(bool skip_frames,
                                                          std::function<void()> wake) {
  auto s = std::make_shared<Subscriber>();
  s->skip_frames_ = skip_frames;
  s->wake_ = std::move(wake);
  MutexLock lock(&mu_);
  s->capacity_ = capacity_;
  subscribers_.push_back(s);
  return s;
}

void EventHub::Unsubscribe(const std::shared_ptr<Subscriber>& subscriber) {
  MutexLock lock(&mu_);
  subscribers_.erase(std::remove(subscribers_.begin(), subscribers_.end(), subscriber),
                     subscribers_.end());
}

void EventHub::Publish(aibo::v1::Event event) {
  std::vector<std::shared_ptr<Subscriber>> targets;
  {
    MutexLock lock(&mu_);
    event.set_seq(++seq_);
    event.set_time_us(std::chrono::duration_cast<std::chrono::microseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count());
    if (subscribers_.empty()) return;
    targets = subscribers_;
  }
  const bool is_frame = event.has_frame();
  auto shared = std::make_shared<const aibo::v1::Event>(std::move(event));
  for (const auto& s : targets) {
    if (is_frame && s->skip_frames_) continue;
    bool wake = false;
    {
      MutexLock lock(&s->mu_);
      if (s->queue_.size() >= s->capacity_) {
        s->queue_.pop_front();
        ++s->dropped_;
        s->dropped_total_.fetch_add(1);
        dropped_total_.fetch_add(1);
      }
      s->queue_.push_back(shared);
      wake = s->waiting_;
      s->waiting_ = false;
    }
    if (wake && s->wake_) s->wake_();
  }
}

void EventHub::Publish(BrainEvent event) { Publish(ToProto(event)); }

size_t EventHub::subscribers() const {
  MutexLock lock(&mu_);
  return subscribers_.size();
}

void EventHub::set_capacity(size_t capacity) {
  MutexLock lock(&mu_);
  capacity_ = std::max<size_t>(1, capacity);
}

}  // namespace aibo::server
