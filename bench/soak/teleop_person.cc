#include "bench/soak/teleop_person.h"

#include "learning/actions.h"

namespace aibo::soak {

void Teleop::Lose(const std::string& why) {
  ++stats_.lost;
  if (stats_.lost_why.size() < 5) {
    stats_.lost_why.push_back("command " + std::to_string(pending_->seq) + " (" +
                              learning::ActionNameForId(pending_->action) + "): " + why);
  }
  pending_.reset();
  cv_.notify_all();
}

void Teleop::Write() {
  std::mt19937 rng(1);
  auto next = Clock::now();
  uint64_t seq = 0;
  while (!stopping_.load()) {
    v1::TeleopRequest r;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!stats_.ended.empty()) break;
      r.set_seq(++seq);
      if (pending_ && pending_->stage == Stage::kQueued &&
          Clock::now() - pending_->queued_at > queued_limit_) {
        Lose("queued " + std::to_string(queued_limit_.count()) + " ms ago and not run; " +
             std::to_string(pending_->passed_by) +
             " other commands were acknowledged since");
      }
      const bool idle = commands_on_ && !Outstanding() && Clock::now() >= next_command_;
      if (idle && judge_due_) {
        judge_due_ = false;
        judging_ = seq;
        ++stats_.judgements;
        if (++judgement_count_ % 2 == 1) {
          r.mutable_praise();
        } else {
          r.mutable_scold();
        }
      } else if (idle) {
        const int action = actions_[rng() % actions_.size()];
        r.set_command(action);
        pending_ = Pending{seq, action, Stage::kSent, {}, 0};
        ++stats_.sent;
      } else {
        r.mutable_heartbeat();
      }
      ++stats_.messages;
    }
    if (!stream_->Write(r)) break;
    next += period_;
    const auto now = Clock::now();
    if (now > next + period_) {
      std::lock_guard<std::mutex> lock(mu_);
      ++stats_.late_ticks;
      next = now;  // keep the rate from here; no burst to catch up
    }
    std::this_thread::sleep_until(next);
  }
}

void Teleop::Read() {
  v1::TeleopUpdate u;
  while (stream_->Read(&u)) {
    std::lock_guard<std::mutex> lock(mu_);
    OnUpdate(u);
    cv_.notify_all();
  }
  const grpc::Status s = stream_->Finish();
  std::lock_guard<std::mutex> lock(mu_);
  if (!stopping_.load()) {
    stats_.ended = std::to_string(s.error_code()) + " " + s.error_message();
    if (pending_ && pending_->stage != Stage::kSent) Lose("the stream ended");
    pending_.reset();
  }
  judging_ = 0;
  cv_.notify_all();
}

void Teleop::OnUpdate(const v1::TeleopUpdate& u) {
  std::mt19937& rng = gap_rng_;
  if (u.has_accepted()) {
    accepted_ = true;
  } else if (u.has_queued()) {
    if (pending_ && u.seq() == pending_->seq && pending_->stage == Stage::kSent) {
      pending_->stage = Stage::kQueued;
      pending_->queued_at = Clock::now();
      ++stats_.queued;
    }
  } else if (u.has_action()) {
    const bool ours = u.action().source() == v1::ACTION_SOURCE_PERSON && pending_ &&
                      u.seq() == pending_->seq && pending_->stage != Stage::kRunning;
    if (ours) {
      pending_->stage = Stage::kRunning;
      ++stats_.acknowledged;
      return;
    }
    if (u.action().source() == v1::ACTION_SOURCE_POLICY) ++stats_.policy_actions;
    if (pending_ && pending_->stage == Stage::kRunning) {
      Lose("command " + std::to_string(u.action().command_id()) + " (" +
           u.action().action().name() + ") was sent before it finished");
    } else if (pending_ && pending_->stage == Stage::kQueued) {
      // Queued is answered at once, the ActionTaken of the actions ahead only
      // once their records commit: these may still be those.
      ++pending_->passed_by;
    }
  } else if (u.has_step()) {
    if (pending_ && pending_->stage == Stage::kRunning) {
      if (u.step().action().id() == pending_->action) {
        ++stats_.executed;
        pending_.reset();
        if (stats_.executed % 10 == 0) judge_due_ = true;
        next_command_ = Clock::now() + milliseconds(rng() % 500);
      } else {
        Lose("the step after it was " + u.step().action().name());
      }
    }
  } else if (u.has_rejected()) {
    if (pending_ && u.seq() == pending_->seq) {
      if (pending_->stage == Stage::kRunning) {
        Lose("acknowledged, then refused: " + u.rejected().message());
      } else {
        ++stats_.refused;  // said at once, or when its queued turn came: not lost
        ++stats_.refusals[u.rejected().message().substr(0, 64)];
        pending_.reset();
      }
    } else if (u.seq() == judging_) {
      judging_ = 0;
    }
  } else if (u.has_feedback()) {
    if (u.seq() == judging_) {
      judging_ = 0;
      ++stats_.judged;
    }
  }
}

}  // namespace aibo::soak
