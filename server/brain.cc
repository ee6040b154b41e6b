#include "server/brain.h"

#include <algorithm>
#include <cmath>

#include <spdlog/spdlog.h>

#include "aibo/v1/control.pb.h"
#include "aibo/v1/events.pb.h"
#include "aibo/v1/policy.pb.h"
#include "aibo/v1/robot_link.pb.h"
#include "aibo/v1/teleop.pb.h"
#include "server/dream_job.h"
#include "server/event_hub.h"
#include "server/metrics.h"

namespace aibo::server {
namespace {

using learning::ActionId;
using learning::ActionSource;
using learning::Outcome;
using learning::RewardKind;

class SystemClock final : public learning::Clock {
 public:
  int64_t NowMicros() const override {
    return std::chrono::duration_cast<std::chrono::microseconds>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
  }
};

aibo::v1::ActionSource ToProto(ActionSource s) {
  return s == ActionSource::kPolicy ? aibo::v1::ACTION_SOURCE_POLICY
                                    : aibo::v1::ACTION_SOURCE_PERSON;
}
aibo::v1::RewardKind ToProto(RewardKind k) {
  return static_cast<aibo::v1::RewardKind>(k);
}
aibo::v1::Outcome ToProto(Outcome o) { return static_cast<aibo::v1::Outcome>(o); }

void SetAction(ActionId id, aibo::v1::Action* out) {
  out->set_id(static_cast<int>(id));
  out->set_name(std::string(learning::ActionName(id)));
}

void FillEntry(const learning::RewardEntry& e, const learning::ActionSet& actions,
               aibo::v1::RewardEntry* out) {
  out->set_id(e.id);
  out->set_kind(ToProto(e.kind));
  out->set_keyed_on_transition(e.keyed_on_transition);
  out->set_state(e.key.state);
  out->set_previous_state(e.key.previous);
  out->set_action_id(e.keyed_on_transition && e.key.action >= 0
                         ? static_cast<int>(actions.at(e.key.action))
                         : -1);
  out->set_remote_control(e.remote_control);
  out->set_positive(e.positive);
  out->set_negative(e.negative);
  out->set_reward(e.reward);
}

// Raw values in sensor order from named proto values; INVALID_ARGUMENT names
// the field and the sensor.
Status ValuesFrom(const learning::StateSpace& space,
                  const google::protobuf::RepeatedPtrField<aibo::v1::SensorValue>& values,
                  std::string_view field, std::vector<double>* raw) {
  raw->resize(space.num_sensors());
  for (int i = 0; i < space.num_sensors(); ++i) {
    const std::string& name = space.sensor(i).name;
    const aibo::v1::SensorValue* found = nullptr;
    for (const auto& v : values) {
      if (v.name() == name) {
        found = &v;
        break;
      }
    }
    const std::string where = std::string(field) + ": sensor '" + name + "'";
    if (found == nullptr) return InvalidArgumentError(where + " is missing");
    switch (found->value_case()) {
      case aibo::v1::SensorValue::kRaw:
        (*raw)[i] = static_cast<double>(found->raw());
        break;
      case aibo::v1::SensorValue::kReal:
        if (std::isnan(found->real())) return InvalidArgumentError(where + " is NaN");
        if (!std::isfinite(found->real()))
          return InvalidArgumentError(where + " is infinite");
        (*raw)[i] = found->real();
        break;
      case aibo::v1::SensorValue::kUnparsed:
        return InvalidArgumentError(where + " is not a number: '" + found->unparsed() +
                                    "'");
      case aibo::v1::SensorValue::VALUE_NOT_SET:
        return InvalidArgumentError(where + " has no value");
    }
  }
  return Status::Ok();
}

}  // namespace

StatusOr<std::unique_ptr<Brain>> Brain::Create(boost::asio::io_context& io,
                                               BrainOptions options) {
  auto own_clock = std::make_unique<SystemClock>();
  learning::LearnerOptions lo;
  lo.seed = options.seed;
  lo.clock = options.clock != nullptr ? options.clock : own_clock.get();
  DriverFactory factory = options.driver_factory ? options.driver_factory
                                                 : DriverFactory(MakeUnrecordedDriver);
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<LearnerDriver> driver,
                        factory(options.learner, lo));
  std::unique_ptr<Brain> brain(new Brain(io, std::move(options), std::move(driver)));
  brain->own_clock_ = std::move(own_clock);
  brain->clock_ = lo.clock;
  return brain;
}

Brain::Brain(boost::asio::io_context& io, BrainOptions options,
             std::unique_ptr<LearnerDriver> driver)
    : strand_(boost::asio::make_strand(io)),
      options_(std::move(options)),
      config_(options_.learner),
      clock_(options_.clock),
      driver_(std::move(driver)),
      started_(std::chrono::steady_clock::now()),
      mode_(options_.initial_mode),
      lease_timer_(strand_),
      action_timer_(strand_) {}

Brain::~Brain() { dream_.reset(); }

int64_t Brain::NowMicros() const { return clock_ != nullptr ? clock_->NowMicros() : 0; }

void Brain::Publish(aibo::v1::Event event) { options_.hub->Publish(std::move(event)); }

void Brain::Fault(const std::string& what, const std::string& message,
                  uint64_t command_id) {
  aibo::v1::Event e;
  e.mutable_fault()->set_what(what);
  e.mutable_fault()->set_message(message);
  e.mutable_fault()->set_command_id(command_id);
  Publish(std::move(e));
}

void Brain::PublishLink() {
  aibo::v1::Event e;
  e.mutable_link()->set_linked(robot_ != nullptr);
  e.mutable_link()->set_lost(robot_lost_);
  if (robot_ != nullptr) e.mutable_link()->set_peer(robot_->peer());
  Publish(std::move(e));
}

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

DriverAck Brain::OnCommit(Committed then) {
  auto strand = strand_;
  return [this, strand, then = std::move(then)](const Status& s) {
    boost::asio::post(strand, [this, then, s] {
      if (!s.ok()) {
        Fault("store_error",
              "the experience store could not keep an event: " + s.message(), 0);
      }
      if (then) then(s);
    });
  };
}

DriverAck Brain::TeleopReply(std::shared_ptr<aibo::v1::TeleopUpdate> update,
                             uint64_t seq) {
  const uint64_t generation = teleop_generation_;
  return OnCommit([this, update = std::move(update), seq, generation](const Status& s) {
    if (teleop_ == nullptr || generation != teleop_generation_) return;
    if (s.ok()) {
      if (update->kind_case() != aibo::v1::TeleopUpdate::KIND_NOT_SET)
        teleop_->Send(*update);
      return;
    }
    aibo::v1::TeleopUpdate u;
    u.set_seq(seq);
    u.mutable_rejected()->set_code(static_cast<int>(s.code()));
    u.mutable_rejected()->set_message("not recorded: " + s.message());
    teleop_->Send(u);
  });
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
  queued_command_.reset();
  auto update = std::make_shared<aibo::v1::TeleopUpdate>();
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
  {
    aibo::v1::Event e;
    e.mutable_episode_end()->set_episode(r->episode);
    e.mutable_episode_end()->set_outcome(positive ? aibo::v1::OUTCOME_SUCCESS
                                                  : aibo::v1::OUTCOME_FAILURE);
    Publish(std::move(e));
  }
  return r;
}

void Brain::PublishReward(uint64_t episode, uint64_t state,
                          const learning::Reward& reward, const std::string& cause) {
  aibo::v1::Event e;
  auto* rw = e.mutable_reward();
  rw->set_episode(episode);
  rw->set_state(state);
  rw->set_kind(ToProto(reward.kind));
  rw->set_value(reward.value);
  rw->set_cause(cause);
  Publish(std::move(e));
}

void Brain::AnnounceFeedback(const learning::FeedbackResult& r, bool positive,
                             const std::string& cause, uint64_t seq,
                             aibo::v1::TeleopUpdate* update) {
  (positive ? options_.metrics->rewards_positive : options_.metrics->rewards_negative)
      .fetch_add(1);
  PublishReward(r.episode, r.state, r.reward,
                (positive ? "praise: " : "scold: ") + cause);
  update->set_seq(seq);
  update->mutable_feedback()->set_episode(r.episode);
  update->mutable_feedback()->set_state(r.state);
  update->mutable_feedback()->set_reward_entry(r.reward_entry);
  update->mutable_feedback()->set_verdict(ToProto(r.reward.kind));
}

StatusOr<learning::FeedbackResult> Brain::JudgeEnding(bool positive,
                                                      const std::string& cause,
                                                      uint64_t seq) {
  auto update = std::make_shared<aibo::v1::TeleopUpdate>();
  StatusOr<learning::FeedbackResult> r =
      driver_->JudgeEnding(positive, TeleopReply(update, seq));
  if (!r.ok()) return r;
  self_ending_->judged = true;
  AnnounceFeedback(*r, positive,
                   cause + " (judges episode " + std::to_string(r->episode) +
                       ", which the robot ended itself)",
                   seq, update.get());
  update->mutable_feedback()->set_ending(true);
  return r;
}

void Brain::EndEpisode(Outcome outcome, uint64_t seq) {
  Interrupt("episode ended");
  const uint64_t episode = driver_->learner().episode();
  const uint32_t steps = driver_->learner().step();
  // Nothing to send on success; a failure is rejected once known.
  Status s = driver_->EndEpisode(
      outcome, TeleopReply(std::make_shared<aibo::v1::TeleopUpdate>(), seq));
  if (!s.ok()) {
    Fault("episode_end_not_recorded", s.message(), 0);
    if (teleop_ != nullptr) {
      aibo::v1::TeleopUpdate u;
      u.set_seq(seq);
      u.mutable_rejected()->set_code(static_cast<int>(s.code()));
      u.mutable_rejected()->set_message(s.message());
      teleop_->Send(u);
    }
    return;
  }
  if (outcome == Outcome::kAborted) options_.metrics->episodes_aborted.fetch_add(1);
  aibo::v1::Event e;
  e.mutable_episode_end()->set_episode(episode);
  e.mutable_episode_end()->set_steps(steps);
  e.mutable_episode_end()->set_outcome(ToProto(outcome));
  Publish(std::move(e));
}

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
          u.mutable_rejected()->set_message("stop: the robot stopped, but " + c.message());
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

StatusOr<Mode> Brain::SetMode(std::string_view name, Committed committed) {
  AIBO_ASSIGN_OR_RETURN(Mode to, ModeFromName(name));
  AIBO_RETURN_IF_ERROR(CheckModeTransition(mode_, to, robot_ != nullptr, dreaming()));
  const Mode from = mode_;
  if (to == Mode::kIdle || to == Mode::kOffline) {
    if (from != to)
      Interrupt(std::string("mode ") + std::string(ModeName(to)), committed);
  }
  if (committed && (from == to || !(to == Mode::kIdle || to == Mode::kOffline))) {
    boost::asio::post(strand_, [committed] { committed(Status::Ok()); });
  }
  if (from == to) return from;
  if (!TakesCommands(to)) queued_command_.reset();
  mode_ = to;
  driver_->SetMode(ModeName(to));
  aibo::v1::Event e;
  e.mutable_mode()->set_mode(std::string(ModeName(to)));
  e.mutable_mode()->set_previous(std::string(ModeName(from)));
  Publish(std::move(e));
  return from;
}

void Brain::FillStatus(aibo::v1::StatusReply* reply) const {
  reply->set_mode(std::string(ModeName(mode_)));
  reply->set_robot_linked(robot_ != nullptr);
  if (robot_ != nullptr) reply->set_robot_peer(robot_->peer());
  reply->set_robot_lost(robot_lost_);
  reply->set_episode(driver_->learner().episode());
  reply->set_step(driver_->learner().step());
  const learning::QTable* q = driver_->learner().q_table();
  reply->set_table_states(q != nullptr ? q->num_states() : 0);
  const learning::RewardModel& rm = driver_->learner().reward_model();
  reply->set_remote_control_entries(rm.num_remote_control());
  reply->set_positive_final_entries(rm.num_positive());
  reply->set_negative_final_entries(rm.num_negative());
  reply->set_store_health(driver_->Health());
  reply->set_uptime_s(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
  if (teleop_ != nullptr) reply->set_teleop_holder(teleop_->peer());
  reply->set_fingerprint(driver_->learner().Fingerprint());
  reply->set_steps_total(steps_total_);
}

void Brain::FillParams(aibo::v1::LearnerParams* p) const {
  // The learner's own values: after a restart they are what the log recorded.
  if (std::optional<learning::LiveParams> live = driver_->learner().live_params()) {
    p->set_alpha(live->alpha);
    p->set_gamma(live->gamma);
    p->set_lambda(live->lambda);
    p->set_beta(live->beta);
    p->set_remote_control_reward(live->remote_control_reward);
  } else {
    p->set_beta(config_.policy.beta);
  }
  p->set_memory_length(config_.memory_length);
  static constexpr const char* kKinds[] = {"equal_width", "edges",     "log",
                                           "quantile",    "value_map", "integer"};
  for (const learning::SensorSpec& s : config_.sensors) {
    auto* d = p->add_sensors();
    d->set_name(s.name);
    d->set_kind(kKinds[static_cast<int>(s.discretizer.kind())]);
    d->set_description(s.discretizer.Describe());
    d->set_bins(s.discretizer.radix());
  }
}

Status Brain::SetParams(const aibo::v1::SetParamsRequest& request, Committed committed) {
  AIBO_RETURN_IF_ERROR(RefuseWhileDreaming("params"));
  const aibo::v1::LearnerParams& p = request.params();
  if (p.sensors_size() > 0) {
    return InvalidArgumentError(
        "params.sensors: discretization is set in the config file, not live");
  }
  learning::LearnerConfig next = config_;
  if (std::optional<learning::LiveParams> live = driver_->learner().live_params()) {
    next.td.alpha = live->alpha;
    next.td.gamma = live->gamma;
    next.td.lambda = live->lambda;
    next.policy.beta = live->beta;
    next.policy.epsilon = live->epsilon;
    next.reward.remote_control_reward = live->remote_control_reward;
  }
  if (p.has_alpha()) next.td.alpha = p.alpha();
  if (p.has_gamma()) next.td.gamma = p.gamma();
  if (p.has_lambda()) next.td.lambda = p.lambda();
  if (p.has_beta()) next.policy.beta = p.beta();
  if (p.has_remote_control_reward())
    next.reward.remote_control_reward = p.remote_control_reward();
  if (p.has_memory_length()) next.memory_length = p.memory_length();
  Status valid = learning::ValidateConfig(next);
  if (!valid.ok()) return valid.WithContext("params");
  if (next.memory_length != config_.memory_length) {
    if (!request.reset_table()) {
      return FailedPreconditionError(
          "params.memory_length: changing it changes the state space; set reset_table to "
          "start "
          "a new table");
    }
    if (driver_->Health() != "none") {
      return FailedPreconditionError(
          "params.memory_length: the experience store keeps the learner's configuration; "
          "change "
          "it in the config file and restart (the log is re-derived)");
    }
    learning::LearnerOptions lo;
    lo.seed = options_.seed;
    lo.clock = clock_;
    AIBO_ASSIGN_OR_RETURN(std::unique_ptr<LearnerDriver> fresh,
                          MakeUnrecordedDriver(next, lo));
    Interrupt("learner reset");
    driver_ = std::move(fresh);
    config_ = next;
    if (committed) boost::asio::post(strand_, [committed] { committed(Status::Ok()); });
    return Status::Ok();
  }
  learning::LiveParams live;
  live.alpha = next.td.alpha;
  live.gamma = next.td.gamma;
  live.lambda = next.td.lambda;
  live.beta = next.policy.beta;
  live.epsilon = next.policy.epsilon;
  live.remote_control_reward = next.reward.remote_control_reward;
  if (driver_->learner().live_params() == live) {
    if (committed) boost::asio::post(strand_, [committed] { committed(Status::Ok()); });
    return Status::Ok();  // nothing changes, nothing to record
  }
  AIBO_RETURN_IF_ERROR(driver_->SetParams(live, OnCommit(std::move(committed))));
  config_.td = next.td;
  config_.policy = next.policy;
  config_.reward = next.reward;
  return Status::Ok();
}

Status Brain::Query(const aibo::v1::PolicyQuery& query, aibo::v1::PolicyAnswer* answer) {
  StatusOr<learning::Explanation> ex = learning::Explanation{};
  if (query.has_state()) {
    std::vector<double> raw;
    AIBO_RETURN_IF_ERROR(ValuesFrom(driver_->learner().state_space(),
                                    query.state().sensors(), "state.sensors", &raw));
    std::vector<ActionId> memory;
    for (int id : query.state().memory()) {
      StatusOr<ActionId> a = learning::ActionFromInt(id);
      if (!a.ok() || !driver_->learner().actions().Contains(*a)) {
        return InvalidArgumentError("state.memory: action id " + std::to_string(id) +
                                    " is not an enabled action");
      }
      memory.push_back(*a);
    }
    if (static_cast<int>(memory.size()) >
        driver_->learner().state_space().memory_length()) {
      return InvalidArgumentError(
          "state.memory: " + std::to_string(memory.size()) +
          " actions given, memory length is " +
          std::to_string(driver_->learner().state_space().memory_length()));
    }
    ex = driver_->learner().Explain(raw, memory);
  } else {
    ex = driver_->learner().Explain();
  }
  if (!ex.ok()) return ex.status();
  answer->set_state(ex->state);
  answer->set_visited(ex->visited);
  for (int b : ex->bins) answer->add_bins(b);
  for (ActionId a : ex->memory) answer->add_memory(static_cast<int>(a));
  const learning::ActionSet& actions = driver_->learner().actions();
  for (int i = 0; i < actions.size(); ++i) {
    auto* av = answer->add_actions();
    SetAction(actions.at(i), av->mutable_action());
    if (i < static_cast<int>(ex->q.size())) av->set_q(ex->q[i]);
    if (i < static_cast<int>(ex->probabilities.size()))
      av->set_probability(ex->probabilities[i]);
  }
  SetAction(ex->greedy, answer->mutable_greedy());
  for (const auto& e : ex->rewards) FillEntry(e, actions, answer->add_rewards());
  answer->set_explanation(ex->text);
  return Status::Ok();
}

void Brain::ListRewardEntries(aibo::v1::ListRewardEntriesReply* reply) const {
  for (const auto& e : driver_->learner().reward_model().List()) {
    FillEntry(e, driver_->learner().actions(), reply->add_entries());
  }
}

Status Brain::DeleteRewardEntry(uint64_t id, Committed committed) {
  AIBO_RETURN_IF_ERROR(RefuseWhileDreaming("id: deleting reward entry " + std::to_string(id)));
  Status s = driver_->RemoveRewardEntry(id, OnCommit(std::move(committed)));
  if (!s.ok()) return Status(s.code(), "id: " + s.message());
  return Status::Ok();
}

StatusOr<std::vector<StoredEpisode>> Brain::Episodes() const {
  return driver_->Episodes();
}

Status Brain::DeleteEpisode(uint64_t id) {
  AIBO_RETURN_IF_ERROR(RefuseWhileDreaming("id: deleting episode " + std::to_string(id)));
  Status s = driver_->DeleteEpisode(id);
  if (s.ok()) return s;
  const std::string name = "episode " + std::to_string(id);
  if (s.message().find(name) != std::string::npos) return s;
  return Status(s.code(), "deleting " + name + ": " + s.message());
}

StatusOr<uint64_t> Brain::Snapshot() { return driver_->Snapshot(); }

void Brain::SetTimeouts(std::chrono::milliseconds lease,
                        std::chrono::milliseconds action) {
  options_.lease_timeout = lease;
  options_.action_timeout = action;
}

void Brain::Quiesce() {
  if (dream_ != nullptr) {
    dream_.reset();  // cancels and waits for its thread
    aibo::v1::DreamProgress last = DreamMessage();
    last.set_phase("cancelled");
    last.set_message("aibod is shutting down; the table is unchanged");
    EndDream(std::move(last));
  }
  Interrupt("aibod is shutting down");
  if (teleop_ != nullptr) {
    TeleopChannel* holder = teleop_;
    DetachTeleop(holder);
    holder->Close(UnavailableError("aibod is shutting down"));
  }
  (void)driver_->Flush();
}

// --- Dreaming ---

Status Brain::RefuseWhileDreaming(const std::string& what) const {
  if (dream_ == nullptr) return Status::Ok();
  return FailedPreconditionError(what + ": dream " + std::to_string(dream_id_) +
                                 " is running on the learner; wait for it to end or "
                                 "cancel it (aiboctl dream cancel)");
}

Status Brain::StartDream(const aibo::v1::StartDreamingRequest& req,
                         DreamObserver observer) {
  if (mode_ != Mode::kOffline) {
    return FailedPreconditionError("dreaming: aibod is in " + std::string(ModeName(mode_)) +
                                   " mode; dreams run in offline mode (aiboctl mode set "
                                   "offline)");
  }
  if (dream_ != nullptr) {
    return FailedPreconditionError("dreaming: dream " + std::to_string(dream_id_) +
                                   " is running; cancel it or wait for it to end");
  }
  learning::DreamOptions o = options_.dreaming;
  o.progress = nullptr;
  o.cancel = nullptr;
  o.filter = learning::EpisodeFilter{};
  if (req.sweeps() > 0) {
    if (req.sweeps() > 100000000) {
      return InvalidArgumentError("sweeps: at most 100000000, got " +
                                  std::to_string(req.sweeps()));
    }
    o.max_passes = static_cast<int>(req.sweeps());
  }
  if (req.has_tolerance()) o.tolerance = req.tolerance();
  if (req.since_us() != 0) o.filter.since_micros = req.since_us();
  for (int oc : req.outcomes()) {
    if (oc < 0 || oc > static_cast<int>(learning::Outcome::kAborted)) {
      return InvalidArgumentError("outcomes: unknown outcome " + std::to_string(oc));
    }
    o.filter.outcomes.push_back(static_cast<learning::Outcome>(oc));
  }
  for (const std::string& m : req.modes()) {
    StatusOr<Mode> mode = ModeFromName(m);
    if (!mode.ok()) return InvalidArgumentError("modes: unknown mode '" + m + "'");
    o.filter.modes.push_back(m);
  }
  if (req.has_rbf()) o.rbf = req.rbf();
  if (req.rbf_width_size() > 0) o.rbf_width.assign(req.rbf_width().begin(), req.rbf_width().end());
  if (req.has_fading_memory()) o.fading_memory = req.fading_memory();
  if (req.has_model_replay()) o.model_replay = req.model_replay();
  if (req.threads() > 0) o.threads = static_cast<int>(std::min<uint32_t>(req.threads(), 64));
  learning::Learner& learner = driver_->learner();
  Status valid = learning::ValidateDreamOptions(learner.state_space(), o);
  if (!valid.ok()) return InvalidArgumentError(valid.message());
  std::unique_ptr<learning::DreamInputs> inputs;
  AIBO_RETURN_IF_ERROR(learner.CopyDreamInputs(&inputs));
  AIBO_ASSIGN_OR_RETURN(DreamSource source, driver_->PrepareDream());

  const uint64_t id = ++dream_id_;
  dream_fingerprint_ = learner.Fingerprint();
  dream_upto_ = source.upto_seq;
  dream_options_ = o;
  dream_observer_ = std::move(observer);
  dream_progress_ = std::make_unique<DreamJobProgress>();
  spdlog::info("dream {}: started over records 1..{} ({} passes at most{}{}{})", id,
               dream_upto_, o.max_passes, o.rbf ? ", RBF" : "",
               o.fading_memory ? ", fading memory" : "",
               o.model_replay ? ", model replay" : "");
  dream_ = std::make_unique<DreamJob>(
      std::move(inputs), std::move(source), o,
      [this, id](const DreamJobProgress& p) {
        boost::asio::post(strand_, [this, id, p] { OnDreamProgress(id, p); });
      },
      [this, id](StatusOr<learning::DreamResult> r) {
        auto shared = std::make_shared<StatusOr<learning::DreamResult>>(std::move(r));
        boost::asio::post(strand_,
                          [this, id, shared] { OnDreamDone(id, std::move(*shared)); });
      });
  return Status::Ok();
}

bool Brain::CancelDream() {
  if (dream_ == nullptr) return false;
  dream_->Cancel();
  return true;
}

aibo::v1::DreamProgress Brain::DreamMessage() const {
  aibo::v1::DreamProgress m;
  m.set_dream_id(dream_id_);
  if (dream_progress_ == nullptr) return m;
  const DreamJobProgress& p = *dream_progress_;
  const int limit = std::max(1, dream_options_.max_passes);
  m.set_phase(p.loaded ? "dreaming" : "loading");
  m.set_episodes(p.episodes);
  m.set_transitions(p.transitions);
  m.set_episodes_done(p.pass.episodes_done);
  m.set_episodes_total(p.episodes * static_cast<uint64_t>(limit));
  m.set_sweep(static_cast<uint32_t>(p.pass.pass));
  m.set_fraction(std::min(1.0, static_cast<double>(p.pass.pass) / limit));
  m.set_updates(p.pass.updates);
  m.set_max_change(p.pass.max_change);
  m.set_eta_s(p.pass.eta_seconds);
  return m;
}

void Brain::OnDreamProgress(uint64_t id, const DreamJobProgress& p) {
  if (id != dream_id_ || dream_ == nullptr) return;
  *dream_progress_ = p;
  aibo::v1::DreamProgress m = DreamMessage();
  if (dream_observer_) dream_observer_(m);
  aibo::v1::Event e;
  auto* d = e.mutable_dreaming();
  d->set_fraction(m.fraction());
  d->set_sweep(m.sweep());
  d->set_updates(m.updates());
  d->set_max_change(m.max_change());
  d->set_eta_s(m.eta_s());
  d->set_phase(m.phase());
  d->set_dream_id(id);
  Publish(std::move(e));
}

void Brain::EndDream(aibo::v1::DreamProgress last) {
  last.set_done(true);
  spdlog::info("dream {}: {}{}{}", last.dream_id(), last.phase(),
               last.message().empty() ? "" : ": ", last.message());
  if (dream_observer_) dream_observer_(last);
  dream_observer_ = nullptr;
  aibo::v1::Event e;
  auto* d = e.mutable_dreaming();
  d->set_fraction(last.fraction());
  d->set_sweep(last.sweep());
  d->set_updates(last.updates());
  d->set_max_change(last.max_change());
  d->set_phase(last.phase());
  d->set_done(true);
  d->set_installed(last.installed());
  d->set_dream_id(last.dream_id());
  Publish(std::move(e));
}

void Brain::OnDreamDone(uint64_t id, StatusOr<learning::DreamResult> r) {
  if (id != dream_id_ || dream_ == nullptr) return;
  dream_.reset();  // its thread has delivered this and is ending
  aibo::v1::DreamProgress last = DreamMessage();
  if (!r.ok()) {
    const bool cancelled = r.status().code() == StatusCode::kCancelled;
    last.set_phase(cancelled ? "cancelled" : "failed");
    last.set_message(cancelled ? "cancelled; the table is unchanged"
                               : r.status().ToString() + "; the table is unchanged");
    EndDream(std::move(last));
    return;
  }
  last.set_sweep(static_cast<uint32_t>(r->passes));
  last.set_updates(r->updates);
  last.set_planning_updates(r->planning_updates);
  last.set_max_change(r->max_change);
  last.set_converged(r->converged);
  last.set_episodes(r->episodes);
  last.set_transitions(r->transitions);
  last.set_eta_s(0);
  last.set_fraction(1);
  if (r->episodes == 0) {
    last.set_phase("empty");
    last.set_message("no stored episode matched, so there was nothing to dream over; "
                     "the table is unchanged");
    EndDream(std::move(last));
    return;
  }
  if (driver_->learner().Fingerprint() != dream_fingerprint_) {
    last.set_phase("failed");
    last.set_message("the learner changed while dreaming; the dream's table was not "
                     "installed");
    EndDream(std::move(last));
    return;
  }
  const uint64_t states = r->table.num_states();
  Status s = driver_->InstallDream(
      std::move(r->table), dream_options_, dream_upto_,
      OnCommit([this, last, states](const Status& c) mutable {
        last.set_installed(c.ok());
        last.set_phase(c.ok() ? "installed" : "failed");
        last.set_message(c.ok() ? "the table (" + std::to_string(states) +
                                      " states) replaced the live one"
                                : "installed, but the store could not record it: " +
                                      c.ToString());
        EndDream(std::move(last));
      }));
  if (!s.ok()) {
    last.set_phase("failed");
    last.set_message(s.ToString() + "; the table is unchanged");
    EndDream(std::move(last));
  }
}

}  // namespace aibo::server
