// Brain: the robot loop - frames, choosing and dispatching actions, action
// timeouts and interrupts.
#include <algorithm>

#include "aibo/v1/events.pb.h"
#include "aibo/v1/robot_link.pb.h"
#include "aibo/v1/teleop.pb.h"
#include "server/brain.h"
#include "server/metrics.h"
#include "server/proto_convert.h"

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
    aibo::v1::RobotCommand stop;
    stop.mutable_stop()->set_reason(why);
    robot_->Send(stop);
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

void Brain::OnBridgeMessage(RobotChannel* channel, const aibo::v1::BridgeMessage& m) {
  if (channel != robot_) return;
  switch (m.kind_case()) {
    case aibo::v1::BridgeMessage::kFrame:
      OnFrame(m);
      break;
    case aibo::v1::BridgeMessage::kFinished:
      OnFinished(m.finished().command_id(), m.finished().ok(), m.finished().error());
      break;
    case aibo::v1::BridgeMessage::kTouch: {
      if (!options_.touch_feedback) break;
      const auto sensor = m.touch().sensor();
      if (sensor == aibo::v1::TouchEvent::SENSOR_HEAD && TakesFeedback(mode_)) {
        (void)Feedback(true, "head pat", 0);
      } else if (sensor == aibo::v1::TouchEvent::SENSOR_BACK && TakesFeedback(mode_)) {
        (void)Feedback(false, "back press", 0);
      }
      break;
    }
    case aibo::v1::BridgeMessage::kVoice: {
      const int id = m.voice().voice_id();
      auto has = [id](const std::vector<int>& v) {
        return std::find(v.begin(), v.end(), id) != v.end();
      };
      if (TakesFeedback(mode_) && has(options_.praise_voice_ids)) {
        (void)Feedback(true, "voice " + std::to_string(id), 0);
      } else if (TakesFeedback(mode_) && has(options_.scold_voice_ids)) {
        (void)Feedback(false, "voice " + std::to_string(id), 0);
      }
      break;
    }
    case aibo::v1::BridgeMessage::kLost:
      Interrupt("robot lost");
      robot_lost_ = true;
      Fault("robot_lost", m.lost().reason(), 0);
      PublishLink();
      break;
    case aibo::v1::BridgeMessage::kBack:
      robot_lost_ = false;
      PublishLink();
      break;
    case aibo::v1::BridgeMessage::KIND_NOT_SET:
      break;
  }
}

void Brain::OnFrame(const aibo::v1::BridgeMessage& m) {
  frame_arrived_ = std::chrono::steady_clock::now();
  const aibo::v1::SensorFrame& frame = m.frame();
  {
    aibo::v1::Event e;
    *e.mutable_frame() = frame;
    Publish(std::move(e));
  }
  if (mode_ == Mode::kOffline) return;  // the robot holds still; nothing to learn
  Status s =
      ValuesFrom(driver_->learner().state_space(), frame.values(), "frame.values", &raw_);
  if (s.ok() && in_flight_ != 0)
    return;  // mid-action: its result comes after it finishes
  // What the teleop client hears of this step, once its record commits.
  auto update = std::make_shared<aibo::v1::TeleopUpdate>();
  StatusOr<learning::StepResult> r =
      s.ok() ? driver_->Observe(std::span<const double>(raw_), TeleopReply(update, 0))
             : StatusOr<learning::StepResult>(s);
  if (!r.ok()) {
    options_.metrics->rejected_frames.fetch_add(1);
    aibo::v1::RobotCommand reject;
    reject.mutable_rejection()->set_code(static_cast<int>(r.status().code()));
    reject.mutable_rejection()->set_message(r.status().message());
    reject.mutable_rejection()->set_frame_seq(frame.seq());
    if (robot_ != nullptr) robot_->Send(reject);
    Fault("bad_frame", r.status().message(), 0);
    return;
  }
  robot_lost_ = false;
  const learning::StepResult& step = *r;
  {
    aibo::v1::Event e;
    auto* st = e.mutable_state();
    st->set_episode(step.episode);
    st->set_step(step.step);
    st->set_previous(step.previous);
    st->set_state(step.state);
    st->set_transition(step.transition);
    st->set_td_error(step.td_error);
    Publish(std::move(e));
  }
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
    {
      auto* t = update->mutable_step();
      t->set_episode(step.episode);
      t->set_step(step.step);
      t->set_state(step.state);
      SetAction(step.action, t->mutable_action());
      t->set_reward_kind(ToProto(step.reward.kind));
      t->set_reward(step.reward.value);
      t->set_episode_ended(step.episode_ended);
    }
    if (step.episode_ended) {
      self_ending_ = SelfEnding{step.episode, NowMicros(), false};
      if (step.outcome == Outcome::kSuccess)
        options_.metrics->episodes_success.fetch_add(1);
      if (step.outcome == Outcome::kFailure)
        options_.metrics->episodes_failure.fetch_add(1);
      aibo::v1::Event e;
      e.mutable_episode_end()->set_episode(step.episode);
      e.mutable_episode_end()->set_steps(step.step);
      e.mutable_episode_end()->set_outcome(ToProto(step.outcome));
      Publish(std::move(e));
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
      aibo::v1::TeleopUpdate u;
      u.set_seq(queued_seq_);
      u.mutable_rejected()->set_code(static_cast<int>(s.code()));
      u.mutable_rejected()->set_message(s.message());
      teleop_->Send(u);
    }
    return;
  }
  queued_command_.reset();
  if (!PolicyActs(mode_)) return;
  auto update = std::make_shared<aibo::v1::TeleopUpdate>();
  if (!driver_->ChooseInto(&choice_, TeleopReply(update, 0)).ok()) return;
  Dispatch(choice_.action, ActionSource::kPolicy, choice_.probabilities, 0, update.get());
}

Status Brain::PersonAction(ActionId action, uint64_t seq) {
  auto update = std::make_shared<aibo::v1::TeleopUpdate>();
  AIBO_RETURN_IF_ERROR(
      driver_->Act(action, ActionSource::kPerson, TeleopReply(update, seq)));
  Dispatch(action, ActionSource::kPerson, {}, seq, update.get());
  return Status::Ok();
}

void Brain::Dispatch(ActionId action, ActionSource source,
                     std::span<const float> probabilities, uint64_t seq,
                     aibo::v1::TeleopUpdate* update) {
  const uint64_t id = next_command_id_++;
  in_flight_ = id;
  in_flight_source_ = source;
  aibo::v1::RobotCommand cmd;
  auto* ac = cmd.mutable_action();
  ac->set_command_id(id);
  SetAction(action, ac->mutable_action());
  ac->set_timeout_ms(static_cast<uint32_t>(options_.action_timeout.count()));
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
  robot_->Send(cmd);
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
  aibo::v1::Event e;
  auto* chosen = e.mutable_action();
  chosen->set_command_id(id);
  SetAction(action, chosen->mutable_action());
  chosen->set_source(ToProto(source));
  for (float p : probabilities) chosen->add_probabilities(p);
  chosen->set_state(driver_->learner().current_state());
  Publish(std::move(e));
  update->set_seq(seq);
  SetAction(action, update->mutable_action()->mutable_action());
  update->mutable_action()->set_source(ToProto(source));
  update->mutable_action()->set_command_id(id);
}

}  // namespace aibo::server
