#include "learning/feedback_delay.h"

#include <string>

namespace aibo::learning {

Status ValidateFeedbackDelay(const FeedbackDelay& delay, const char* field) {
  constexpr int32_t kMaxMs = 10000;
  if (delay.min_ms < 0 || delay.max_ms < delay.min_ms || delay.max_ms > kMaxMs) {
    return InvalidArgumentError(std::string(field) + " must satisfy 0 <= min <= max <= " +
                                std::to_string(kMaxMs) + " ms, got [" +
                                std::to_string(delay.min_ms) + ", " +
                                std::to_string(delay.max_ms) + "]");
  }
  return Status::Ok();
}

DelayCredit AssignDelayCredit(const FeedbackDelay& delay,
                              std::span<const int64_t> arrivals_micros,
                              int64_t feedback_micros) {
  const size_t n = arrivals_micros.size();
  DelayCredit out;
  out.credit.assign(n, 0.0);
  out.judged = n - 1;
  if (!delay.on()) {
    out.credit[n - 1] = 1.0;
    return out;
  }
  const int64_t newest = feedback_micros - int64_t{delay.min_ms} * 1000;
  const int64_t oldest = feedback_micros - int64_t{delay.max_ms} * 1000;
  size_t within = 0;
  for (size_t k = 0; k < n; ++k) {
    const int64_t t = arrivals_micros[k];
    if (t >= oldest && t <= newest) {
      out.credit[k] = 1.0;
      out.judged = k;
      ++within;
    }
  }
  if (within > 0) {
    for (double& c : out.credit) c /= static_cast<double>(within);
    return out;
  }
  // No arrival within the window: the state the robot was in when it began.
  out.judged = 0;
  for (size_t k = 0; k < n; ++k) {
    if (arrivals_micros[k] <= newest) out.judged = k;
  }
  out.credit[out.judged] = 1.0;
  return out;
}

}  // namespace aibo::learning
