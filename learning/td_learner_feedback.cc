// TdLearner's side of a person's judgements: praise and scolding (with the
// step a delay points to, LearnerConfig::feedback_delay), judgements of the
// endings the robot reached itself, and the episode's path and recent steps
// they are judged against. The rest of the learner is in td_learner.cc.
#include <algorithm>
#include <string>
#include <vector>

#include "learning/td_learner.h"

namespace aibo::learning {

void TdLearner::NotePath(const TransitionKey& t) {
  const RewardOptions& o = reward_.options();
  if (!(o.skip_revisited_finals || o.count_passages) || path_.size() >= kMaxPath) return;
  path_.push_back(reward_.FinalKeyHash(t));
}

void TdLearner::NoteRecent(const TransitionKey& key, int64_t arrived,
                           uint64_t path_before) {
  if (!delay_.on()) return;
  if (recent_.size() >= kMaxRecent) recent_.erase(recent_.begin());
  recent_.push_back(Recent{key, arrived, path_before});
}

size_t TdLearner::PathBeforeCurrent(const TransitionKey& t) const {
  // The last step is the one judged (unless frames without an action came
  // after it, when the key judged is not on the path yet).
  return !path_.empty() && path_.back() == reward_.FinalKeyHash(t) ? path_.size() - 1
                                                                    : path_.size();
}

bool TdLearner::Revisited(const TransitionKey& t, size_t before) const {
  if (!reward_.options().skip_revisited_finals || path_.empty()) return false;
  const auto end = path_.begin() + static_cast<std::ptrdiff_t>(std::min(before, path_.size()));
  return std::find(path_.begin(), end, reward_.FinalKeyHash(t)) != end;
}

StatusOr<FeedbackResult> TdLearner::Feedback(bool positive) {
  if (q_.growth_failed()) return q_.status();
  if (!has_state_) {
    return FailedPreconditionError(
        "episode " + std::to_string(episode_) + " has no observed state to " +
        (positive ? "praise" : "scold") + " (it has just ended or not begun)");
  }
  FeedbackResult result;
  result.episode = episode_;
  result.time_micros = Now();
  TransitionKey key =
      last_.valid ? TransitionKey{true, last_.previous, last_.action, current_}
                  : TransitionKey{false, 0, -1, current_};
  size_t before = PathBeforeCurrent(key);
  DelayCredit credit;
  if (delay_.on() && !recent_.empty()) {
    std::vector<int64_t> arrivals(recent_.size());
    for (size_t k = 0; k < recent_.size(); ++k) arrivals[k] = recent_[k].arrived;
    credit = AssignDelayCredit(delay_, arrivals, result.time_micros);
    result.steps_back = static_cast<uint32_t>(recent_.size() - 1 - credit.judged);
    if (result.steps_back > 0) {
      key = recent_[credit.judged].key;
      before = recent_[credit.judged].path_before;
    }
  }
  result.state = key.state;
  result.revisited = Revisited(key, before);
  if (reward_.options().count_passages) {
    // Every key the episode went through before the one judged.
    reward_.RecordPassages(std::span(path_.data(), std::min(before, path_.size())),
                           reward_.FinalKeyHash(key), positive);
  }
  if (result.revisited) {
    result.reward = reward_.SingleJudgement(positive);
  } else {
    result.reward_entry = reward_.RecordFinal(key, positive);
    MarkRewardState(key.state);
    result.reward = reward_.Lookup(key);
  }
  if (result.steps_back > 0) {
    AIBO_RETURN_IF_ERROR(LearnDelayedFinal(key, result.reward, &result));
  } else if (last_.valid) {
    result.learnt_transition = true;
    if (!last_.applied) {
      result.td_error =
          Update(last_.previous, last_.action, result.reward.value, last_.decay);
    } else {
      // The last update used a bootstrapped target; the traces that carried it
      // are intact, so the same update towards the final reward is a correction.
      result.td_error = result.reward.value - last_.target;
      traces_.Apply(&q_, static_cast<float>(params_.alpha * result.td_error));
    }
    last_.applied = true;
    Replay(last_.previous, last_.action, result.reward, true, current_);
  }
  if (!credit.credit.empty()) {
    AIBO_RETURN_IF_ERROR(SpreadCredit(credit, result.reward.value));
  }
  EndEpisode(positive ? Outcome::kSuccess : Outcome::kFailure);
  if (q_.growth_failed()) return q_.status();
  return result;
}

Status TdLearner::LearnDelayedFinal(const TransitionKey& judged, const Reward& reward,
                                    FeedbackResult* result) {
  // The robot went on after the judged step: its last step learns what it
  // would have without the feedback.
  if (last_.valid && !last_.applied) {
    Update(last_.previous, last_.action, last_.reward + params_.gamma * MaxQ(current_),
           last_.decay);
    last_.applied = true;
  }
  if (!judged.has_previous) return Status::Ok();  // the episode's first state
  float* row = RowToLearn(judged.previous);
  if (row == nullptr) return q_.status();
  result->td_error = reward.value - row[judged.action];
  row[judged.action] += static_cast<float>(params_.alpha * result->td_error);
  result->learnt_transition = true;
  Replay(judged.previous, judged.action, reward, true, judged.state);
  return Status::Ok();
}

Status TdLearner::SpreadCredit(const DelayCredit& credit, double reward) {
  for (size_t k = 0; k < recent_.size(); ++k) {
    const TransitionKey& t = recent_[k].key;
    if (k == credit.judged || credit.credit[k] <= 0 || !t.has_previous) continue;
    float* row = RowToLearn(t.previous);
    if (row == nullptr) return q_.status();
    row[t.action] +=
        static_cast<float>(params_.alpha * credit.credit[k] * (reward - row[t.action]));
  }
  return Status::Ok();
}

StatusOr<FeedbackResult> TdLearner::JudgeEnding(bool positive) {
  if (q_.growth_failed()) return q_.status();
  if (!ending_.open) {
    return FailedPreconditionError(
        std::string("no episode the robot ended itself is open to ") +
        (positive ? "praise" : "scolding") +
        ": none ended so, it was judged already, or a later episode has ended");
  }
  const TransitionKey& key = ending_.key;
  FeedbackResult result;
  result.episode = ending_.episode;
  result.state = key.state;
  // The episode ended the first time it reached this key, so it is never a
  // revisit.
  result.reward_entry = reward_.RecordFinal(key, positive);
  MarkRewardState(key.state);
  result.reward = reward_.Lookup(key);
  // Its traces are gone (and the running episode's are not its own): one
  // update of the transition it ended at, towards the entry's new reward.
  float* row = RowToLearn(key.previous);
  if (row == nullptr) return q_.status();
  result.td_error = result.reward.value - row[key.action];
  row[key.action] += static_cast<float>(params_.alpha * result.td_error);
  result.learnt_transition = true;
  ending_ = Ending{};
  return result;
}

}  // namespace aibo::learning
