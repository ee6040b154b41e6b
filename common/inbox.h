// Inbox<T>: a queue that reader threads fill (a gRPC stream's items, a fake
// peer's messages) and another thread drains with a timed wait, so a peer that
// goes quiet fails the waiter instead of hanging it.
//
// Thread-safe: any number of threads may Push, Close and wait at once. Items
// come out in the order they were pushed. Unbounded: the filler is trusted.
#ifndef AIBO_COMMON_INBOX_H_
#define AIBO_COMMON_INBOX_H_

#include <chrono>
#include <deque>
#include <functional>
#include <optional>
#include <utility>

#include "common/mutex.h"
#include "common/thread_annotations.h"

namespace aibo {

template <typename T>
class Inbox {
 public:
  Inbox() = default;
  Inbox(const Inbox&) = delete;
  Inbox& operator=(const Inbox&) = delete;

  void Push(T v) EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    items_.push_back(std::move(v));
    cv_.SignalAll();
  }

  // No more items will come (the filler's stream ended): waits end once the
  // queue is drained.
  void Close() EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    closed_ = true;
    cv_.SignalAll();
  }

  // The next item; nullopt after `timeout`, or once closed and drained.
  std::optional<T> Pop(std::chrono::milliseconds timeout) EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    cv_.WaitFor(&mu_, timeout,
                [this]() REQUIRES(mu_) { return !items_.empty() || closed_; });
    if (items_.empty()) return std::nullopt;
    T v = std::move(items_.front());
    items_.pop_front();
    return v;
  }

  // The first item matching `pred`, dropping those before it; nullopt after
  // `timeout`, or once closed and drained. `pred` runs with the lock held.
  std::optional<T> WaitFor(const std::function<bool(const T&)>& pred,
                           std::chrono::milliseconds timeout = std::chrono::seconds(10))
      EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      while (!items_.empty()) {
        T v = std::move(items_.front());
        items_.pop_front();
        if (pred(v)) return v;
      }
      if (!cv_.WaitUntil(&mu_, deadline,
                         [this]() REQUIRES(mu_) { return !items_.empty() || closed_; }) ||
          items_.empty()) {
        return std::nullopt;
      }
    }
  }

 private:
  Mutex mu_;
  CondVar cv_;
  std::deque<T> items_ GUARDED_BY(mu_);
  bool closed_ GUARDED_BY(mu_) = false;
};

}  // namespace aibo

#endif  // AIBO_COMMON_INBOX_H_
