#include "clients/teacher/endings.h"

#include "aibo/v1/policy.pb.h"

namespace aibo::teacher {

bool WrongEnding(bool robot_positive, Verdict::Kind step, bool tolerated) {
  if (robot_positive) return step != Verdict::Kind::kSuccess;
  return !tolerated && step != Verdict::Kind::kFailure;
}

EndingJudgement JudgeEndingOf(bool robot_positive, Verdict::Kind step, bool right) {
  if (step == Verdict::Kind::kSuccess) return EndingJudgement::kPraise;
  if (robot_positive) return EndingJudgement::kScold;
  return right && step != Verdict::Kind::kFailure ? EndingJudgement::kNone
                                                  : EndingJudgement::kScold;
}

bool EndingStillOpen(uint64_t ended, uint64_t episode, uint32_t step) {
  return episode == ended + 1 && step == 0;
}

std::optional<uint64_t> FindEndingEntry(const v1::ListRewardEntriesReply& entries,
                                        const EndingKey& key, bool robot_positive) {
  const v1::RewardKind kind =
      robot_positive ? v1::REWARD_KIND_POSITIVE_FINAL : v1::REWARD_KIND_NEGATIVE_FINAL;
  std::optional<uint64_t> by_state;
  for (const v1::RewardEntry& e : entries.entries()) {
    if (e.kind() != kind || e.state() != key.state) continue;
    if (!e.keyed_on_transition()) {
      if (!by_state) by_state = e.id();
      continue;
    }
    if (e.previous_state() == key.previous && e.action_id() == key.action_id)
      return e.id();
  }
  return by_state;
}

}  // namespace aibo::teacher
