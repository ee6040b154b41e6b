// Brain: the teleop lease and the requests of the client holding it.
#include <variant>

#include "server/brain.h"

namespace aibo::server {

using learning::ActionId;
using learning::ActionSource;
using learning::Outcome;

Status Brain::AttachTeleop(TeleopChannel* channel) {
  if (teleop_ != nullptr && teleop_ != channel) {
    return FailedPreconditionError("teleop lease is held by " + teleop_->peer());
  }
  teleop_ = channel;
  ++teleop_generation_;
  ArmLease();
  channel->Send(TeleopUpdate{
      0, TeleopUpdate::Accepted{static_cast<uint64_t>(options_.lease_timeout.count())}});
  return Status::Ok();
}

void Brain::DetachTeleop(TeleopChannel* channel) {
  if (teleop_ != channel) return;
  teleop_ = nullptr;
  ++teleop_generation_;
  ++lease_generation_;
  lease_timer_.cancel();
  // A person who lets go of the controls must not leave their command running.
  if (in_flight_ != 0 && in_flight_source_ == ActionSource::kPerson) {
    Interrupt("teleop client left");
  }
  queued_command_.reset();
  queue_timer_.cancel();
}

void Brain::ArmLease() {
  const uint64_t generation = ++lease_generation_;
  lease_timer_.expires_after(options_.lease_timeout);
  lease_timer_.async_wait([this, generation](const boost::system::error_code& ec) {
    if (ec || generation != lease_generation_) return;
    OnLeaseExpired();
  });
}

void Brain::OnLeaseExpired() {
  if (teleop_ == nullptr) return;
  TeleopChannel* holder = teleop_;
  teleop_ = nullptr;
  ++teleop_generation_;
  queued_command_.reset();
  Interrupt("teleop lease expired");
  const std::string why = "teleop lease expired after " +
                          std::to_string(options_.lease_timeout.count()) +
                          " ms without a message from " + holder->peer();
  Fault("lease_expired", why, 0);
  holder->Close(AbortedError(why));
}

void Brain::QueueCommand(ActionId action, uint64_t seq) {
  queued_command_ = action;
  queued_seq_ = seq;
  const uint64_t generation = ++queue_generation_;
  teleop_->Send(TeleopUpdate{seq, TeleopUpdate::Queued{action}});
  if (driver_->learner().has_state()) {
    queue_timer_.cancel();
    return;
  }
  queue_timer_.expires_after(options_.lease_timeout);
  queue_timer_.async_wait([this, generation](const boost::system::error_code& ec) {
    if (ec || generation != queue_generation_ || driver_->learner().has_state()) return;
    DropQueuedCommand(DeadlineExceededError(
        "command: dropped before it ran: no sensor frame came within " +
        std::to_string(options_.lease_timeout.count()) +
        " ms (the lease) to start the episode"));
  });
}

void Brain::DropQueuedCommand(const Status& why) {
  if (!queued_command_.has_value()) return;
  queued_command_.reset();
  if (teleop_ != nullptr) {
    teleop_->Send(
        TeleopUpdate{queued_seq_, TeleopUpdate::Rejected{why.code(), why.message()}});
  }
}

void Brain::OnTeleopRequest(TeleopChannel* channel, const TeleopCommand& request) {
  if (channel != teleop_) return;
  ArmLease();
  Status s;
  if (const auto* command = std::get_if<TeleopCommand::Command>(&request.kind)) {
    StatusOr<ActionId> a = learning::ActionFromInt(command->action_id);
    if (!a.ok()) {
      s = InvalidArgumentError("command: unknown action id " +
                               std::to_string(command->action_id) + " (ids are 0..23)");
    } else if (!driver_->learner().actions().Contains(*a)) {
      s = InvalidArgumentError("command: action '" +
                               std::string(learning::ActionName(*a)) +
                               "' is not enabled in this learner");
    } else if (!TakesCommands(mode_)) {
      s = FailedPreconditionError("command: mode " + std::string(ModeName(mode_)) +
                                  " does not take commands (teach and combined do)");
    } else if (robot_ == nullptr || robot_lost_) {
      s = FailedPreconditionError("command: no robot is linked");
    } else if (!driver_->learner().has_state() || in_flight_ != 0 ||
               driver_->learner().action_pending()) {
      // The robot is busy, or the episode has not seen its first frame: the
      // person's command goes next (overriding the policy's choice in
      // combined mode).
      QueueCommand(*a, request.seq);
    } else {
      s = PersonAction(*a, request.seq);
    }
  } else if (std::holds_alternative<TeleopCommand::Praise>(request.kind)) {
    s = Feedback(true, "teleop", request.seq).status();
  } else if (std::holds_alternative<TeleopCommand::Scold>(request.kind)) {
    s = Feedback(false, "teleop", request.seq).status();
  } else if (std::holds_alternative<TeleopCommand::EpisodeDone>(request.kind)) {
    if (!TakesFeedback(mode_)) {
      s = FailedPreconditionError("episode_done: mode " + std::string(ModeName(mode_)) +
                                  " has no running episode");
    } else {
      EndEpisode(Outcome::kAborted, request.seq);
    }
  } else if (std::holds_alternative<TeleopCommand::Stop>(request.kind)) {
    TeleopUpdate u{request.seq,
                   TeleopUpdate::Stopped{in_flight_, queued_command_.has_value()}};
    queued_command_.reset();
    const uint64_t generation = teleop_generation_;
    Interrupt("teleop stop", [this, u, generation](const Status& c) mutable {
      if (teleop_ == nullptr || teleop_generation_ != generation) return;
      if (!c.ok()) {
        u.kind = TeleopUpdate::Rejected{c.code(),
                                        "stop: the robot stopped, but " + c.message()};
      }
      teleop_->Send(u);
    });
  } else if (std::holds_alternative<std::monostate>(request.kind)) {
    s = InvalidArgumentError(
        "kind: the request sets none of command, praise, scold, "
        "episode_done, heartbeat, stop");
  }
  if (!s.ok()) {
    channel->Send(
        TeleopUpdate{request.seq, TeleopUpdate::Rejected{s.code(), s.message()}});
  }
}
}  // namespace aibo::server
