// The scripted person: where they put the ball, and their feedback - final
// praise or scolding by teleop, touch or voice, judging the robot's own
// endings, deleting wrong final entries.
#include <thread>

#include "clients/teacher/detail/seed_run.h"
#include "clients/teacher/endings.h"
#include "common/grpc_status.h"

namespace aibo::teacher::detail {

const BallPlacement* SeedRun::ChooseBall(PhaseKind kind, int index) {
  const auto& balls = s_.world.balls;
  if (balls.empty()) return nullptr;
  if (kind == PhaseKind::kTeach) return &balls[index % balls.size()];
  double total = 0;
  for (const auto& b : balls) total += b.weight;
  double r = rng_.Uniform() * total;
  for (const auto& b : balls) {
    if ((r -= b.weight) < 0) return &b;
  }
  return &balls.back();
}

bool SeedRun::AsGiven(bool positive, EpisodeOutcome* out) {
  if (s_.teacher.wrong_feedback > 0 && rng_.Uniform() < s_.teacher.wrong_feedback) {
    out->wrong = true;
    return !positive;
  }
  return positive;
}

uint64_t SeedRun::SendPraiseOrScold(bool positive) {
  v1::TeleopRequest r;
  if (positive)
    r.mutable_praise();
  else
    r.mutable_scold();
  return SendTeleop(r);
}

StatusOr<bool> SeedRun::GiveFeedback(bool positive, uint64_t episode,
                                     uint32_t judged_step, uint64_t judged_state,
                                     EpisodeOutcome* out) {
  positive = AsGiven(positive, out);
  if (s_.teacher.feedback_delay_ms > 0) {
    std::this_thread::sleep_for(milliseconds(s_.teacher.feedback_delay_ms));
  }
  const std::string& channel = s_.teacher.feedback;
  uint64_t seq = 0;
  bool elsewhere = false;  // aibod applied it to another state than the judged one
  if (channel == "teleop") {
    seq = SendPraiseOrScold(positive);
  } else if (channel == "touch") {
    grpc::ClientContext ctx;
    v1::TouchRequest req;
    req.set_where(positive ? v1::TouchRequest::WHERE_HEAD : v1::TouchRequest::WHERE_BACK);
    v1::SimReply reply;
    AIBO_RETURN_IF_ERROR(FromGrpcStatus(world_->Touch(&ctx, req, &reply), "Touch"));
  } else {
    grpc::ClientContext ctx;
    v1::SayRequest req;
    req.set_voice_id(positive ? s_.teacher.praise_voice : s_.teacher.scold_voice);
    v1::SimReply reply;
    AIBO_RETURN_IF_ERROR(FromGrpcStatus(world_->Say(&ctx, req, &reply), "Say"));
  }
  out->feedback = true;
  ++row_.feedback_given;
  if (out->wrong) ++row_.wrong_feedback;
  if (channel == "teleop") {
    // The verdict names the state it judged; a later one means the robot had
    // moved on before the praise arrived.
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (Clock::now() < deadline) {
      std::optional<v1::TeleopUpdate> u = teleop_inbox_.Pop(milliseconds(500));
      // Only aibod's answer to this praise or scolding: a late refusal of an
      // earlier command (one the episode's end overtook) is not about it.
      if (!u || u->seq() != seq) continue;
      if (u->has_rejected()) {
        // The robot ended the episode itself just before the feedback came:
        // there is nothing left to judge, and nothing was learnt from it.
        if (Pump([&] { return ended_.count(episode) > 0; }, milliseconds(2000))) {
          out->feedback = false;
          --row_.feedback_given;
          if (out->wrong) --row_.wrong_feedback;
          out->wrong = false;
          return positive;
        }
        return FailedPreconditionError("aibod refused feedback: " +
                                       u->rejected().message());
      }
      if (u->has_feedback()) {
        elsewhere = u->feedback().state() != judged_state;
        break;
      }
    }
  }
  // A touch or a word is read with the robot's next frame, which in lockstep
  // comes once the held action is released (and so one step late, as it does
  // at any speed when the robot is acting).
  const auto episode_ended = [&] { return ended_.count(episode) > 0; };
  bool ended = false;
  if (channel == "teleop") {
    ended = Pump(episode_ended, milliseconds(10000));
  } else {
    AIBO_ASSIGN_OR_RETURN(ended, PumpStep(episode_ended, milliseconds(10000)));
  }
  if (!ended) {
    return DeadlineExceededError("feedback did not end episode " +
                                 std::to_string(episode));
  }
  // Every state of the episode has come in with its end: a later step means
  // the robot had moved on; else a frame within the judged step changed the
  // state the praise reached (a sensor read differently as the robot stood).
  if (elsewhere) {
    out->late = steps_in_[episode] > judged_step;
    out->restated = !out->late;
    ++(out->late ? result_.late_feedback : result_.restated_feedback);
  }
  return positive;
}

Status SeedRun::JudgeEnding(bool positive, uint64_t episode, EpisodeOutcome* out) {
  // The robot has begun the next episode; stop its first action (idle
  // abandons it and drops a queued correction) and hold it still in a mode
  // that takes feedback, so the judgement reaches aibod before that episode
  // has made a step.
  AIBO_RETURN_IF_ERROR(SetMode("idle"));
  AIBO_RETURN_IF_ERROR(SetMode("teach"));
  {
    // A step may have completed before the robot was stopped (a correction
    // queued in combined mode runs first, or the next episode ended at its
    // first step): then the moment has passed, as it would for a person.
    grpc::ClientContext ctx;
    v1::StatusReply st;
    AIBO_RETURN_IF_ERROR(FromGrpcStatus(control_->GetStatus(&ctx, {}, &st), "GetStatus"));
    if (!EndingStillOpen(episode, st.episode(), st.step())) {
      ++result_.endings_missed;
      return Status::Ok();
    }
  }
  const uint64_t seq = SendPraiseOrScold(AsGiven(positive, out));
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < deadline) {
    std::optional<v1::TeleopUpdate> u = teleop_inbox_.Pop(milliseconds(500));
    // A correction sent as the robot ended the episode is refused (no frame
    // yet in the next one); that refusal is not the judgement's answer.
    if (!u || u->seq() != seq) continue;
    if (u->has_feedback() && u->feedback().ending() &&
        u->feedback().episode() == episode) {
      out->feedback = true;
      ++row_.feedback_given;
      if (out->wrong) ++row_.wrong_feedback;
      ++result_.endings_judged;
      out->judged = true;
      return Status::Ok();
    }
    if (u->has_rejected() || u->has_feedback()) {
      return FailedPreconditionError("aibod did not take the judgement of episode " +
                                     std::to_string(episode) +
                                     " as one of its ending: " + u->DebugString());
    }
  }
  return DeadlineExceededError("no answer to the judgement of episode " +
                               std::to_string(episode));
}

Status SeedRun::RemoveEnding(uint64_t episode, uint32_t steps, int action,
                             bool robot_positive, EpisodeOutcome* out) {
  const auto from = steps > 0 ? senses_at_.find({episode, steps - 1}) : senses_at_.end();
  const auto to = senses_at_.find({episode, steps});
  if (from == senses_at_.end() || to == senses_at_.end()) {
    ++result_.endings_unmatched;
    return Status::Ok();
  }
  const EndingKey key{from->second.second, action, to->second.second};
  v1::ListRewardEntriesReply entries;
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    AIBO_RETURN_IF_ERROR(FromGrpcStatus(policy_->ListRewardEntries(&ctx, {}, &entries),
                                        "ListRewardEntries"));
  }
  const std::optional<uint64_t> id = FindEndingEntry(entries, key, robot_positive);
  if (!id) {
    ++result_.endings_unmatched;
    return Status::Ok();
  }
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  v1::DeleteRewardEntryRequest req;
  req.set_id(*id);
  v1::DeleteRewardEntryReply reply;
  AIBO_RETURN_IF_ERROR(
      FromGrpcStatus(policy_->DeleteRewardEntry(&ctx, req, &reply), "DeleteRewardEntry"));
  ++result_.endings_removed;
  out->removed = true;
  return Status::Ok();
}

}  // namespace aibo::teacher::detail
