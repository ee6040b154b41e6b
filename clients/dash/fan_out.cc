#include "clients/dash/fan_out.h"

#include <algorithm>
#include <cassert>

namespace aibo::dash {

bool FanOut::Subscriber::Pop(Message* out, uint64_t* dropped_before) {
  MutexLock lock(&mu_);
  if (queue_.empty()) {
    waiting_ = true;
    return false;
  }
  *out = std::move(queue_.front());
  queue_.pop_front();
  *dropped_before = dropped_;
  dropped_ = 0;
  return true;
}

uint64_t FanOut::Subscriber::dropped_total() const {
  MutexLock lock(&mu_);
  return dropped_total_;
}

size_t FanOut::Subscriber::queued() const {
  MutexLock lock(&mu_);
  return queue_.size();
}

bool FanOut::Subscriber::Push(const Message& m) {
  MutexLock lock(&mu_);
  if (queue_.size() >= capacity_) {
    queue_.pop_front();
    ++dropped_;
    ++dropped_total_;
  }
  queue_.push_back(m);
  const bool wake = waiting_;
  waiting_ = false;
  return wake;
}

std::shared_ptr<FanOut::Subscriber> FanOut::Subscribe(size_t capacity,
                                                      std::function<void()> wake) {
  assert(capacity >= 1);
  std::shared_ptr<Subscriber> s(new Subscriber(capacity, std::move(wake)));
  MutexLock lock(&mu_);
  subscribers_.push_back(s);
  return s;
}

void FanOut::Unsubscribe(const std::shared_ptr<Subscriber>& subscriber) {
  MutexLock lock(&mu_);
  subscribers_.erase(std::remove(subscribers_.begin(), subscribers_.end(), subscriber),
                     subscribers_.end());
}

void FanOut::Publish(std::string message) {
  const Message m = std::make_shared<const std::string>(std::move(message));
  std::vector<std::shared_ptr<Subscriber>> targets;
  {
    MutexLock lock(&mu_);
    targets = subscribers_;
  }
  for (const auto& s : targets) {
    if (s->Push(m) && s->wake_) s->wake_();
  }
}

size_t FanOut::subscribers() const {
  MutexLock lock(&mu_);
  return subscribers_.size();
}

}  // namespace aibo::dash
