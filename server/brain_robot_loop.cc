// Brain: the robot loop - frames, choosing and dispatching actions, action
// timeouts and interrupts.
#include <algorithm>
#include <variant>

#include "server/brain.h"
#include "server/detail/sensor_values.h"
#include "server/metrics.h"

namespace aibo::server {

using learning::ActionId;
using learning::ActionSource;
using learning::Outcome;
using learning::RewardKind;

Status Brain::AttachRobot(RobotChannel* channel) {
  if (robot_ != nullptr && robot_ != channel) {
    return FailedPreconditionError("robot link is held by " + robot_->peer());
  }
  robot_ = channel;
  robot_lost_ = false;
  PublishLink();
  return Status::Ok();
}

void Brain::DetachRobot(RobotChannel* channel) {
  if (robot_ != channel) return;
  Interrupt("robot link dropped");
  robot_ = nullptr;
  PublishLink();
}

void Brain::Interrupt(const std::string& why, Committed committed) {
  action_timer_.cancel();
  const bool had_action = in_flight_ != 0 || driver_->learner().action_pending();
  if (in_flight_ != 0 && robot_ != nullptr) {
    robot_->Send(RobotCommand{RobotCommand::Stop{why}});
  }
  in_flight_ = 0;
  Status s;
  if (had_action) {
    s = driver_->Interrupt(OnCommit(committed));
    if (s.ok()) return;
    Fault("interrupt_not_recorded", s.message(), 0);
  }
  if (committed) boost::asio::post(strand_, [committed, s] { committed(s); });
}

void Brain::OnBridgeMessage(RobotChannel* channel, const BridgeEvent& m) {
  if (channel != robot_) return;
  if (const auto* frame = std::get_if<SensorFrame>(&m.kind)) {
    OnFrame(*frame);
  } else if (const auto* finished = std::get_if<BridgeEvent::Finished>(&m.kind)) {
    OnFinished(finished->command_id, finished->ok, finished->error);
  } else if (const auto* touch = std::get_if<BridgeEvent::Touch>(&m.kind)) {
    if (!options_.touch_feedback || TouchHeld(touch->sensor)) return;
    using Sensor = BridgeEvent::Touch::Sensor;
    if (touch->sensor == Sensor::kHead && TakesFeedback(mode_)) {
      (void)Feedback(true, "head pat", 0);
    } else if (touch->sensor == Sensor::kBack && TakesFeedback(mode_)) {
      (void)Feedback(false, "back press", 0);
    }
  } else if (const auto* voice = std::get_if<BridgeEvent::Voice>(&m.kind)) {
    const int id = voice->voice_id;
    auto has = [id](const std::vector<int>& v) {
      return std::find(v.begin(), v.end(), id) != v.end();
    };
    if (TakesFeedback(mode_) && has(options_.praise_voice_ids)) {
      (void)Feedback(true, "voice " + std::to_string(id), 0);
    } else if (TakesFeedback(mode_) && has(options_.scold_voice_ids)) {
      (void)Feedback(false, "voice " + std::to_string(id), 0);
    }
  } else if (const auto* lost = std::get_if<BridgeEvent::Lost>(&m.kind)) {
    Interrupt("robot lost");
    robot_lost_ = true;
    Fault("robot_lost", lost->reason, 0);
    PublishLink();
  } else if (std::holds_alternative<BridgeEvent::Back>(m.kind)) {
    robot_lost_ = false;
    PublishLink();
  }
}

bool Brain::TouchHeld(BridgeEvent::Touch::Sensor sensor) {
  std::optional<int64_t>& last = last_touch_micros_[static_cast<size_t>(sensor)];
  const int64_t now = NowMicros();
  const bool held =
      last.has_value() && now - *last < options_.touch_debounce.count() * 1000;
  last = now;
  return held;
}

void Brain::OnFrame(const SensorFrame& frame) {
  frame_arrived_ = std::chrono::steady_clock::now();
  Publish(frame);
  if (mode_ == Mode::kOffline) return;  // the robot holds still; nothing to learn
  Status s =
      ValuesFrom(driver_->learner().state_space(), frame.values, "frame.values", &raw_);
  if (s.ok() && in_flight_ != 0)
    return;  // mid-action: its result comes after it finishes
  // What the teleop client hears of this step, once its record commits.
  auto update = std::make_shared<TeleopUpdate>();
  StatusOr<learning::StepResult> r =
      s.ok() ? driver_->Observe(std::span<const double>(raw_), TeleopReply(update, 0))
             : StatusOr<learning::StepResult>(s);
  if (!r.ok()) {
    options_.metrics->rejected_frames.fetch_add(1);
    if (robot_ != nullptr) {
      robot_->Send(RobotCommand{
          RobotCommand::Rejection{r.status().code(), r.status().message(), frame.seq}});
    }
    Fault("bad_frame", r.status().message(), 0);
    return;
  }
  robot_lost_ = false;
  const learning::StepResult& step = *r;
  Publish(StateChanged{step.episode, step.step, step.previous, step.state,
                       step.transition, step.td_error});
  if (step.transition) {
    ++steps_total_;
    options_.metrics->steps.fetch_add(1);
    if (step.reward.kind != RewardKind::kNone) {
      if (step.reward.kind == RewardKind::kRemoteControl) {
        options_.metrics->rewards_remote_control.fetch_add(1);
      } else if (step.reward.kind == RewardKind::kPositiveFinal) {
        options_.metrics->rewards_positive.fetch_add(1);
      } else {
        options_.metrics->rewards_negative.fetch_add(1);
      }
      PublishReward(step.episode, step.state, step.reward, "transition");
    }
    update->kind = TeleopUpdate::StepTaken{
        step.episode,     step.step,         step.state,        step.action,
        step.reward.kind, step.reward.value, step.episode_ended};
    if (step.episode_ended) {
      self_ending_ = SelfEnding{step.episode, NowMicros(), false};
      if (step.outcome == Outcome::kSuccess)
        options_.metrics->episodes_success.fetch_add(1);
      if (step.outcome == Outcome::kFailure)
        options_.metrics->episodes_failure.fetch_add(1);
      Publish(EpisodeEnded{step.episode, step.step, step.outcome});
    }
  }
  in_frame_ = true;
  NextAction();
  in_frame_ = false;
}

void Brain::OnFinished(uint64_t command_id, bool ok, const std::string& error) {
  if (command_id == 0 || command_id != in_flight_) return;  // stale: stopped or timed out
  action_timer_.cancel();
  in_flight_ = 0;
  if (!ok) {
    Fault("action_failed",
          error.empty() ? "the robot could not perform the action" : error, command_id);
    if (Status s = driver_->Interrupt(OnCommit({})); !s.ok()) {
      Fault("interrupt_not_recorded", s.message(), command_id);
    }
  }
}

void Brain::NextAction() {
  if (robot_ == nullptr || robot_lost_ || in_flight_ != 0 ||
      driver_->learner().action_pending() || !driver_->learner().has_state()) {
    return;
  }
  if (queued_command_.has_value() && TakesCommands(mode_)) {
    const ActionId a = *queued_command_;
    queued_command_.reset();
    if (Status s = PersonAction(a, queued_seq_); !s.ok() && teleop_ != nullptr) {
      teleop_->Send(
          TeleopUpdate{queued_seq_, TeleopUpdate::Rejected{s.code(), s.message()}});
    }
    return;
  }
  queued_command_.reset();
  if (!PolicyActs(mode_)) return;
  auto update = std::make_shared<TeleopUpdate>();
  if (!driver_->ChooseInto(&choice_, TeleopReply(update, 0)).ok()) return;
  Dispatch(choice_.action, ActionSource::kPolicy, choice_.probabilities, 0, update.get());
}

Status Brain::PersonAction(ActionId action, uint64_t seq) {
  auto update = std::make_shared<TeleopUpdate>();
  AIBO_RETURN_IF_ERROR(
      driver_->Act(action, ActionSource::kPerson, TeleopReply(update, seq)));
  Dispatch(action, ActionSource::kPerson, {}, seq, update.get());
  return Status::Ok();
}

void Brain::Dispatch(ActionId action, ActionSource source,
                     std::span<const float> probabilities, uint64_t seq,
                     TeleopUpdate* update) {
  const uint64_t id = next_command_id_++;
  in_flight_ = id;
  in_flight_source_ = source;
  // Counted before the command leaves, so whoever sees the command sees it
  // counted (the send only queues the write).
  if (in_frame_) {
    options_.metrics->step_latency.Observe(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - frame_arrived_)
            .count());
  }
  (source == ActionSource::kPolicy ? options_.metrics->actions_policy
                                   : options_.metrics->actions_person)
      .fetch_add(1);
  robot_->Send(RobotCommand{RobotCommand::Act{
      id, action, static_cast<uint32_t>(options_.action_timeout.count())}});
  action_timer_.expires_after(options_.action_timeout);
  action_timer_.async_wait([this, id](const boost::system::error_code& ec) {
    if (ec || in_flight_ != id) return;
    options_.metrics->action_timeouts.fetch_add(1);
    Fault("action_timeout",
          "the robot did not finish command " + std::to_string(id) + " within " +
              std::to_string(options_.action_timeout.count()) + " ms",
          id);
    Interrupt("action timed out");
  });
  Publish(ActionChosen{id, action, source,
                       std::vector<float>(probabilities.begin(), probabilities.end()),
                       driver_->learner().current_state()});
  update->seq = seq;
  update->kind = TeleopUpdate::ActionTaken{action, source, id};
}

}  // namespace aibo::server
