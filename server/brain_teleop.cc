// Brain: the teleop lease and the requests of the client holding it.
#include "aibo/v1/teleop.pb.h"
#include "server/brain.h"
#include "server/proto_convert.h"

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
  aibo::v1::TeleopUpdate u;
  u.mutable_accepted()->set_lease_timeout_ms(options_.lease_timeout.count());
  channel->Send(u);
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

void Brain::OnTeleopRequest(TeleopChannel* channel,
                            const aibo::v1::TeleopRequest& request) {
  if (channel != teleop_) return;
  ArmLease();
  Status s;
  switch (request.kind_case()) {
    case aibo::v1::TeleopRequest::kCommand: {
      StatusOr<ActionId> a = learning::ActionFromInt(request.command());
      if (!a.ok()) {
        s = InvalidArgumentError("command: unknown action id " +
                                 std::to_string(request.command()) + " (ids are 0..23)");
      } else if (!driver_->learner().actions().Contains(*a)) {
        s = InvalidArgumentError("command: action '" +
                                 std::string(learning::ActionName(*a)) +
                                 "' is not enabled in this learner");
      } else if (!TakesCommands(mode_)) {
        s = FailedPreconditionError("command: mode " + std::string(ModeName(mode_)) +
                                    " does not take commands (teach and combined do)");
      } else if (robot_ == nullptr || robot_lost_) {
        s = FailedPreconditionError("command: no robot is linked");
      } else if (!driver_->learner().has_state()) {
        s = FailedPreconditionError("command: no sensor frame yet in this episode");
      } else if (in_flight_ != 0 || driver_->learner().action_pending()) {
        // The robot is busy; the person's command goes next (overriding the
        // policy's choice in combined mode).
        queued_command_ = *a;
        queued_seq_ = request.seq();
        aibo::v1::TeleopUpdate u;
        u.set_seq(request.seq());
        SetAction(*a, u.mutable_queued()->mutable_action());
        channel->Send(u);
      } else {
        s = PersonAction(*a, request.seq());
      }
      break;
    }
    case aibo::v1::TeleopRequest::kPraise:
      s = Feedback(true, "teleop", request.seq()).status();
      break;
    case aibo::v1::TeleopRequest::kScold:
      s = Feedback(false, "teleop", request.seq()).status();
      break;
    case aibo::v1::TeleopRequest::kEpisodeDone:
      if (!TakesFeedback(mode_)) {
        s = FailedPreconditionError("episode_done: mode " + std::string(ModeName(mode_)) +
                                    " has no running episode");
      } else {
        EndEpisode(Outcome::kAborted, request.seq());
      }
      break;
    case aibo::v1::TeleopRequest::kHeartbeat:
      break;
    case aibo::v1::TeleopRequest::kStop: {
      aibo::v1::TeleopUpdate u;
      u.set_seq(request.seq());
      u.mutable_stopped()->set_command_id(in_flight_);
      u.mutable_stopped()->set_dropped_queued(queued_command_.has_value());
      queued_command_.reset();
      const uint64_t generation = teleop_generation_;
      Interrupt("teleop stop", [this, u, generation](const Status& c) mutable {
        if (teleop_ == nullptr || teleop_generation_ != generation) return;
        if (!c.ok()) {
          u.mutable_rejected()->set_code(static_cast<int>(c.code()));
          u.mutable_rejected()->set_message("stop: the robot stopped, but " +
                                            c.message());
        }
        teleop_->Send(u);
      });
      break;
    }
    case aibo::v1::TeleopRequest::KIND_NOT_SET:
      s = InvalidArgumentError(
          "kind: the request sets none of command, praise, scold, "
          "episode_done, heartbeat, stop");
      break;
  }
  if (!s.ok()) {
    aibo::v1::TeleopUpdate u;
    u.set_seq(request.seq());
    u.mutable_rejected()->set_code(static_cast<int>(s.code()));
    u.mutable_rejected()->set_message(s.message());
    channel->Send(u);
  }
}

}  // namespace aibo::server
