// The learner's only view of time: an injected clock stamps transitions.
#ifndef AIBO_LEARNING_CLOCK_H_
#define AIBO_LEARNING_CLOCK_H_

#include <chrono>
#include <cstdint>

namespace aibo::learning {

// Implementations must be safe to call from the thread that owns the learner.
class Clock {
 public:
  virtual ~Clock() = default;
  // Microseconds since the Unix epoch (or any fixed origin, for tests).
  virtual int64_t NowMicros() const = 0;
};

// The wall clock (the system clock's microseconds since the Unix epoch).
class SystemClock final : public Clock {
 public:
  int64_t NowMicros() const override {
    return std::chrono::duration_cast<std::chrono::microseconds>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
  }
};

// A clock that only moves when told to; for tests and for replaying a log.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(int64_t start = 0) : now_(start) {}
  int64_t NowMicros() const override { return now_; }
  void Set(int64_t micros) { now_ = micros; }
  void Advance(int64_t micros) { now_ += micros; }

 private:
  int64_t now_;
};

// A clock that reads another (or the wall clock) until told to show a
// recorded time: a learner rebuilt from its log sees each event at the time
// it was recorded, so whatever it learns from times (a person's delay) is
// learnt again exactly.
class ReplayClock final : public Clock {
 public:
  explicit ReplayClock(const Clock* live = nullptr) : live_(live) {}
  int64_t NowMicros() const override {
    if (replaying_) return recorded_;
    return live_ != nullptr ? live_->NowMicros() : wall_.NowMicros();
  }
  void ShowRecorded(int64_t micros) {
    replaying_ = true;
    recorded_ = micros;
  }
  void ShowLive() { replaying_ = false; }

 private:
  const Clock* live_;
  SystemClock wall_;
  bool replaying_ = false;
  int64_t recorded_ = 0;
};

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_CLOCK_H_
