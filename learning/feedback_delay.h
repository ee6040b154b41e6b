// FeedbackDelay: which recent step a person's praise or scolding judges, and how
// its credit spreads over the others (beyond the thesis; after TAMER's credit
// assignment, Knox & Stone 2009).
//
// A person judges an arrival - the robot reaching a state - and their feedback
// comes some time d after it, d uniform on [min_ms, max_ms]. Given feedback at
// time T and the arrival times t_0 < ... < t_n of the episode's recent steps,
// step k's credit is proportional to the delay density at T - t_k: the steps
// that arrived within the window [T - max, T - min] share the credit equally.
// They are equally likely to be the step judged; the one judged is the latest
// of them: the feedback moves back only as far as the shortest delay forces.
// (Measured: judging the one nearest the mean delay instead judged a step
// before the person's last command when they praised their own demonstration
// a second later - the learning test fell from 96% to 26-34%,
// experiments/NOTEBOOK.md.) When no step arrived within the window, the step judged
// is the one the robot was in when the window began - the latest arrival at
// least `min_ms` before the feedback, or the oldest step when every step is
// younger - and it alone has the credit.
//
// min = max > 0 is a person of exactly that delay; 0 and 0 (off) judges the
// step at which the feedback arrives, as the thesis does. Times are those of
// the learner's clock, so the delay is meaningful only when that clock runs
// with the world the person sees (not in a lockstep simulation).
#ifndef AIBO_LEARNING_FEEDBACK_DELAY_H_
#define AIBO_LEARNING_FEEDBACK_DELAY_H_

#include <cstdint>
#include <span>
#include <vector>

#include "common/status.h"

namespace aibo::learning {

struct FeedbackDelay {
  int32_t min_ms = 0;
  int32_t max_ms = 0;
  bool on() const { return max_ms > 0; }
};

// The delay of a person watching the robot, when nobody measured theirs: praise
// and scolding come 0.2-2 s after the step they judge. The recommended
// profile's default (learner_profile.h).
inline constexpr FeedbackDelay kPersonDelay{200, 2000};

// OK, or INVALID_ARGUMENT naming `field`: 0 <= min <= max <= 10000 ms.
Status ValidateFeedbackDelay(const FeedbackDelay& delay, const char* field);

struct DelayCredit {
  size_t judged = 0;            // index into the arrivals
  std::vector<double> credit;   // per arrival; sums to 1
};

// REQUIRES: arrivals non-empty, in non-decreasing order. With the delay off,
// the last arrival is judged and has all the credit.
DelayCredit AssignDelayCredit(const FeedbackDelay& delay,
                              std::span<const int64_t> arrivals_micros,
                              int64_t feedback_micros);

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_FEEDBACK_DELAY_H_
