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

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_CLOCK_H_
