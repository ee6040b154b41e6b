// Brain: feedback - praise and scolding, judging endings, reward events.
#include <variant>

#include "server/brain.h"
#include "server/metrics.h"

namespace aibo::server {

using learning::Outcome;

StatusOr<learning::FeedbackResult> Brain::Feedback(bool positive,
                                                   const std::string& cause,
                                                   uint64_t seq) {
  if (!TakesFeedback(mode_)) {
    return FailedPreconditionError("mode " + std::string(ModeName(mode_)) +
                                   " does not take " +
                                   (positive ? "praise" : "scolding"));
  }
  // Feedback soon after the robot ended an episode itself, before the episode
  // begun since has completed a step, is about that ending.
  const int64_t window =
      std::chrono::duration_cast<std::chrono::microseconds>(options_.ending_feedback)
          .count();
  if (self_ending_ && window > 0 && NowMicros() - self_ending_->at_micros <= window &&
      driver_->learner().step() == 0) {
    if (!self_ending_->judged &&
        driver_->learner().judgeable_ending() == self_ending_->episode) {
      return JudgeEnding(positive, cause, seq);
    }
    if (self_ending_->judged) {
      return FailedPreconditionError(
          "episode " + std::to_string(self_ending_->episode) +
          ", which the robot ended itself, was judged already; feedback for the "
          "running episode is taken once it has made a step, or " +
          std::to_string(options_.ending_feedback.count()) + " ms after that ending");
    }
  }
  // The judged state is the current one; an action still running is abandoned.
  action_timer_.cancel();
  in_flight_ = 0;
  DropQueuedCommand(AbortedError(std::string("command: dropped before it ran: ") +
                                 (positive ? "praise" : "a scolding") +
                                 " ended the episode"));
  auto update = std::make_shared<TeleopUpdate>();
  StatusOr<learning::FeedbackResult> r =
      driver_->Feedback(positive, TeleopReply(update, seq));
  if (!r.ok()) return r;
  (positive ? options_.metrics->episodes_success : options_.metrics->episodes_failure)
      .fetch_add(1);
  AnnounceFeedback(*r, positive,
                   cause + (r->revisited ? " (reached earlier in this episode: not "
                                           "stored as a final state)"
                                         : ""),
                   seq, update.get());
  Publish(EpisodeEnded{r->episode, 0, positive ? Outcome::kSuccess : Outcome::kFailure});
  return r;
}

void Brain::PublishReward(uint64_t episode, uint64_t state,
                          const learning::Reward& reward, const std::string& cause) {
  Publish(RewardGiven{episode, state, reward.kind, reward.value, cause});
}

void Brain::AnnounceFeedback(const learning::FeedbackResult& r, bool positive,
                             const std::string& cause, uint64_t seq,
                             TeleopUpdate* update) {
  (positive ? options_.metrics->rewards_positive : options_.metrics->rewards_negative)
      .fetch_add(1);
  PublishReward(r.episode, r.state, r.reward,
                (positive ? "praise: " : "scold: ") + cause);
  AnnounceAmbiguity(r, positive);
  update->seq = seq;
  update->kind =
      TeleopUpdate::Feedback{r.episode, r.state, r.reward_entry, r.reward.kind};
}

StatusOr<learning::FeedbackResult> Brain::JudgeEnding(bool positive,
                                                      const std::string& cause,
                                                      uint64_t seq) {
  auto update = std::make_shared<TeleopUpdate>();
  StatusOr<learning::FeedbackResult> r =
      driver_->JudgeEnding(positive, TeleopReply(update, seq));
  if (!r.ok()) return r;
  self_ending_->judged = true;
  AnnounceFeedback(*r, positive,
                   cause + " (judges episode " + std::to_string(r->episode) +
                       ", which the robot ended itself)",
                   seq, update.get());
  std::get<TeleopUpdate::Feedback>(update->kind).ending = true;
  return r;
}

void Brain::EndEpisode(Outcome outcome, uint64_t seq) {
  Interrupt("episode ended");
  const uint64_t episode = driver_->learner().episode();
  const uint32_t steps = driver_->learner().step();
  // Nothing to send on success; a failure is rejected once known.
  Status s =
      driver_->EndEpisode(outcome, TeleopReply(std::make_shared<TeleopUpdate>(), seq));
  if (!s.ok()) {
    Fault("episode_end_not_recorded", s.message(), 0);
    if (teleop_ != nullptr) {
      teleop_->Send(TeleopUpdate{seq, TeleopUpdate::Rejected{s.code(), s.message()}});
    }
    return;
  }
  if (outcome == Outcome::kAborted) options_.metrics->episodes_aborted.fetch_add(1);
  Publish(EpisodeEnded{episode, steps, outcome});
}

}  // namespace aibo::server
