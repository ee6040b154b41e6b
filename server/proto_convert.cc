#include "server/proto_convert.h"

#include <string>
#include <type_traits>
#include <variant>

namespace aibo::server {
namespace {

namespace v1 = aibo::v1;
using learning::ActionId;
using learning::ActionSource;
using learning::Outcome;
using learning::RewardKind;

v1::ActionSource ToProto(ActionSource s) {
  return s == ActionSource::kPolicy ? v1::ACTION_SOURCE_POLICY : v1::ACTION_SOURCE_PERSON;
}
v1::RewardKind ToProto(RewardKind k) { return static_cast<v1::RewardKind>(k); }
v1::Outcome ToProto(Outcome o) { return static_cast<v1::Outcome>(o); }

void SetAction(ActionId id, v1::Action* out) {
  out->set_id(static_cast<int>(id));
  out->set_name(std::string(learning::ActionName(id)));
}

std::vector<SensorReading> FromProto(
    const google::protobuf::RepeatedPtrField<v1::SensorValue>& values) {
  std::vector<SensorReading> out;
  out.reserve(values.size());
  for (const v1::SensorValue& v : values) {
    SensorReading r{v.name(), std::monostate{}};
    switch (v.value_case()) {
      case v1::SensorValue::kRaw:
        r.value = v.raw();
        break;
      case v1::SensorValue::kReal:
        r.value = v.real();
        break;
      case v1::SensorValue::kUnparsed:
        r.value = v.unparsed();
        break;
      case v1::SensorValue::VALUE_NOT_SET:
        break;
    }
    out.push_back(std::move(r));
  }
  return out;
}

void ToProto(const SensorFrame& frame, v1::SensorFrame* out) {
  for (const SensorReading& r : frame.values) {
    v1::SensorValue* v = out->add_values();
    v->set_name(r.name);
    if (const auto* raw = std::get_if<int64_t>(&r.value)) v->set_raw(*raw);
    if (const auto* real = std::get_if<double>(&r.value)) v->set_real(*real);
    if (const auto* text = std::get_if<std::string>(&r.value)) v->set_unparsed(*text);
  }
  out->set_robot_time_ms(frame.robot_time_ms);
  out->set_seq(frame.seq);
}

}  // namespace

BridgeEvent FromProto(const v1::BridgeMessage& m) {
  BridgeEvent e;
  switch (m.kind_case()) {
    case v1::BridgeMessage::kFrame:
      e.kind = SensorFrame{FromProto(m.frame().values()), m.frame().robot_time_ms(),
                           m.frame().seq()};
      break;
    case v1::BridgeMessage::kFinished:
      e.kind = BridgeEvent::Finished{m.finished().command_id(), m.finished().ok(),
                                     m.finished().error()};
      break;
    case v1::BridgeMessage::kTouch: {
      using Sensor = BridgeEvent::Touch::Sensor;
      Sensor sensor = Sensor::kUnspecified;
      if (m.touch().sensor() == v1::TouchEvent::SENSOR_HEAD) sensor = Sensor::kHead;
      if (m.touch().sensor() == v1::TouchEvent::SENSOR_BACK) sensor = Sensor::kBack;
      if (m.touch().sensor() == v1::TouchEvent::SENSOR_CHIN) sensor = Sensor::kChin;
      e.kind = BridgeEvent::Touch{sensor};
      break;
    }
    case v1::BridgeMessage::kVoice:
      e.kind = BridgeEvent::Voice{m.voice().voice_id()};
      break;
    case v1::BridgeMessage::kLost:
      e.kind = BridgeEvent::Lost{m.lost().reason()};
      break;
    case v1::BridgeMessage::kBack:
      e.kind = BridgeEvent::Back{};
      break;
    case v1::BridgeMessage::KIND_NOT_SET:
      break;
  }
  return e;
}

TeleopCommand FromProto(const v1::TeleopRequest& r) {
  TeleopCommand c;
  c.seq = r.seq();
  switch (r.kind_case()) {
    case v1::TeleopRequest::kCommand:
      c.kind = TeleopCommand::Command{r.command()};
      break;
    case v1::TeleopRequest::kPraise:
      c.kind = TeleopCommand::Praise{};
      break;
    case v1::TeleopRequest::kScold:
      c.kind = TeleopCommand::Scold{};
      break;
    case v1::TeleopRequest::kEpisodeDone:
      c.kind = TeleopCommand::EpisodeDone{};
      break;
    case v1::TeleopRequest::kHeartbeat:
      c.kind = TeleopCommand::Heartbeat{};
      break;
    case v1::TeleopRequest::kStop:
      c.kind = TeleopCommand::Stop{};
      break;
    case v1::TeleopRequest::KIND_NOT_SET:
      break;
  }
  return c;
}

ParamsChange FromProto(const v1::SetParamsRequest& request) {
  const v1::LearnerParams& p = request.params();
  ParamsChange c;
  if (p.has_alpha()) c.alpha = p.alpha();
  if (p.has_gamma()) c.gamma = p.gamma();
  if (p.has_lambda()) c.lambda = p.lambda();
  if (p.has_beta()) c.beta = p.beta();
  if (p.has_remote_control_reward()) c.remote_control_reward = p.remote_control_reward();
  if (p.has_memory_length()) c.memory_length = p.memory_length();
  c.sets_sensors = p.sensors_size() > 0;
  c.reset_table = request.reset_table();
  return c;
}

PolicyQuery FromProto(const v1::PolicyQuery& query) {
  PolicyQuery q;
  if (query.has_state()) {
    q.state = PolicyQuery::State{
        FromProto(query.state().sensors()),
        std::vector<int>(query.state().memory().begin(), query.state().memory().end())};
  }
  if (query.has_state_key()) q.state_key = query.state_key();
  return q;
}

DreamRequest FromProto(const v1::StartDreamingRequest& req) {
  DreamRequest d;
  d.sweeps = req.sweeps();
  if (req.has_tolerance()) d.tolerance = req.tolerance();
  d.since_us = req.since_us();
  d.outcomes.assign(req.outcomes().begin(), req.outcomes().end());
  d.modes.assign(req.modes().begin(), req.modes().end());
  if (req.has_rbf()) d.rbf = req.rbf();
  d.rbf_width.assign(req.rbf_width().begin(), req.rbf_width().end());
  if (req.has_fading_memory()) d.fading_memory = req.fading_memory();
  if (req.has_model_replay()) d.model_replay = req.model_replay();
  d.threads = req.threads();
  return d;
}

v1::RobotCommand ToProto(const RobotCommand& command) {
  v1::RobotCommand out;
  if (const auto* act = std::get_if<RobotCommand::Act>(&command.kind)) {
    auto* ac = out.mutable_action();
    ac->set_command_id(act->command_id);
    SetAction(act->action, ac->mutable_action());
    ac->set_timeout_ms(act->timeout_ms);
  } else if (const auto* stop = std::get_if<RobotCommand::Stop>(&command.kind)) {
    out.mutable_stop()->set_reason(stop->reason);
  } else if (const auto* r = std::get_if<RobotCommand::Rejection>(&command.kind)) {
    out.mutable_rejection()->set_code(static_cast<int>(r->code));
    out.mutable_rejection()->set_message(r->message);
    out.mutable_rejection()->set_frame_seq(r->frame_seq);
  }
  return out;
}

v1::TeleopUpdate ToProto(const TeleopUpdate& update) {
  v1::TeleopUpdate out;
  out.set_seq(update.seq);
  std::visit(
      [&out](const auto& k) {
        using K = std::decay_t<decltype(k)>;
        if constexpr (std::is_same_v<K, TeleopUpdate::Accepted>) {
          out.mutable_accepted()->set_lease_timeout_ms(k.lease_timeout_ms);
        } else if constexpr (std::is_same_v<K, TeleopUpdate::ActionTaken>) {
          SetAction(k.action, out.mutable_action()->mutable_action());
          out.mutable_action()->set_source(ToProto(k.source));
          out.mutable_action()->set_command_id(k.command_id);
        } else if constexpr (std::is_same_v<K, TeleopUpdate::StepTaken>) {
          auto* t = out.mutable_step();
          t->set_episode(k.episode);
          t->set_step(k.step);
          t->set_state(k.state);
          SetAction(k.action, t->mutable_action());
          t->set_reward_kind(ToProto(k.reward_kind));
          t->set_reward(k.reward);
          t->set_episode_ended(k.episode_ended);
        } else if constexpr (std::is_same_v<K, TeleopUpdate::Feedback>) {
          auto* f = out.mutable_feedback();
          f->set_episode(k.episode);
          f->set_state(k.state);
          f->set_reward_entry(k.reward_entry);
          f->set_verdict(ToProto(k.verdict));
          f->set_ending(k.ending);
        } else if constexpr (std::is_same_v<K, TeleopUpdate::Rejected>) {
          out.mutable_rejected()->set_code(static_cast<int>(k.code));
          out.mutable_rejected()->set_message(k.message);
        } else if constexpr (std::is_same_v<K, TeleopUpdate::Queued>) {
          SetAction(k.action, out.mutable_queued()->mutable_action());
        } else if constexpr (std::is_same_v<K, TeleopUpdate::Stopped>) {
          out.mutable_stopped()->set_command_id(k.command_id);
          out.mutable_stopped()->set_dropped_queued(k.dropped_queued);
        }
      },
      update.kind);
  return out;
}

v1::DreamProgress ToProto(const DreamProgress& p) {
  v1::DreamProgress m;
  m.set_dream_id(p.dream_id);
  m.set_phase(p.phase);
  m.set_message(p.message);
  m.set_episodes(p.episodes);
  m.set_transitions(p.transitions);
  m.set_episodes_done(p.episodes_done);
  m.set_episodes_total(p.episodes_total);
  m.set_sweep(p.sweep);
  m.set_fraction(p.fraction);
  m.set_updates(p.updates);
  m.set_planning_updates(p.planning_updates);
  m.set_max_change(p.max_change);
  m.set_converged(p.converged);
  m.set_eta_s(p.eta_s);
  m.set_done(p.done);
  m.set_installed(p.installed);
  return m;
}

v1::Event ToProto(const BrainEvent& event) {
  v1::Event e;
  std::visit(
      [&e](const auto& k) {
        using K = std::decay_t<decltype(k)>;
        if constexpr (std::is_same_v<K, SensorFrame>) {
          ToProto(k, e.mutable_frame());
        } else if constexpr (std::is_same_v<K, StateChanged>) {
          auto* st = e.mutable_state();
          st->set_episode(k.episode);
          st->set_step(k.step);
          st->set_previous(k.previous);
          st->set_state(k.state);
          st->set_transition(k.transition);
          st->set_td_error(k.td_error);
        } else if constexpr (std::is_same_v<K, ActionChosen>) {
          auto* chosen = e.mutable_action();
          chosen->set_command_id(k.command_id);
          SetAction(k.action, chosen->mutable_action());
          chosen->set_source(ToProto(k.source));
          for (float p : k.probabilities) chosen->add_probabilities(p);
          chosen->set_state(k.state);
        } else if constexpr (std::is_same_v<K, RewardGiven>) {
          auto* rw = e.mutable_reward();
          rw->set_episode(k.episode);
          rw->set_state(k.state);
          rw->set_kind(ToProto(k.kind));
          rw->set_value(k.value);
          rw->set_cause(k.cause);
        } else if constexpr (std::is_same_v<K, ModeChanged>) {
          e.mutable_mode()->set_mode(std::string(ModeName(k.mode)));
          e.mutable_mode()->set_previous(std::string(ModeName(k.previous)));
        } else if constexpr (std::is_same_v<K, EpisodeEnded>) {
          e.mutable_episode_end()->set_episode(k.episode);
          e.mutable_episode_end()->set_steps(k.steps);
          e.mutable_episode_end()->set_outcome(ToProto(k.outcome));
        } else if constexpr (std::is_same_v<K, DreamingChanged>) {
          auto* d = e.mutable_dreaming();
          d->set_fraction(k.fraction);
          d->set_sweep(k.sweep);
          d->set_updates(k.updates);
          d->set_max_change(k.max_change);
          d->set_eta_s(k.eta_s);
          d->set_phase(k.phase);
          d->set_done(k.done);
          d->set_installed(k.installed);
          d->set_dream_id(k.dream_id);
        } else if constexpr (std::is_same_v<K, FaultReported>) {
          e.mutable_fault()->set_what(k.what);
          e.mutable_fault()->set_message(k.message);
          e.mutable_fault()->set_command_id(k.command_id);
        } else if constexpr (std::is_same_v<K, LinkChanged>) {
          e.mutable_link()->set_linked(k.linked);
          e.mutable_link()->set_lost(k.lost);
          e.mutable_link()->set_peer(k.peer);
        } else if constexpr (std::is_same_v<K, AmbiguityFound>) {
          auto* a = e.mutable_ambiguity();
          a->set_episode(k.episode);
          ToProto(k.entry, a->mutable_entry());
          a->set_cause(k.cause);
          a->set_message(k.message);
        }
      },
      event);
  return e;
}

void ToProto(const StatusInfo& s, v1::StatusReply* out) {
  out->set_mode(std::string(ModeName(s.mode)));
  out->set_robot_linked(s.robot_linked);
  out->set_robot_peer(s.robot_peer);
  out->set_robot_lost(s.robot_lost);
  out->set_episode(s.episode);
  out->set_step(s.step);
  out->set_table_states(s.table_states);
  out->set_remote_control_entries(s.remote_control_entries);
  out->set_positive_final_entries(s.positive_final_entries);
  out->set_negative_final_entries(s.negative_final_entries);
  out->set_store_health(s.store_health);
  out->set_uptime_s(s.uptime_s);
  out->set_teleop_holder(s.teleop_holder);
  out->set_fingerprint(s.fingerprint);
  out->set_steps_total(s.steps_total);
  v1::PersonConsistency* c = out->mutable_person();
  c->set_consistency(s.person_consistency);
  c->set_repeated_judgements(s.repeated_judgements);
  c->set_disagreements(s.disagreements);
  c->set_lead_to_end(s.lead_to_end);
}

void ToProto(const ParamsInfo& p, v1::LearnerParams* out) {
  if (p.alpha) out->set_alpha(*p.alpha);
  if (p.gamma) out->set_gamma(*p.gamma);
  if (p.lambda) out->set_lambda(*p.lambda);
  if (p.beta) out->set_beta(*p.beta);
  if (p.remote_control_reward) out->set_remote_control_reward(*p.remote_control_reward);
  out->set_memory_length(p.memory_length);
  for (const ParamsInfo::Sensor& s : p.sensors) {
    auto* d = out->add_sensors();
    d->set_name(s.name);
    d->set_kind(s.kind);
    d->set_description(s.description);
    d->set_bins(s.bins);
  }
}

void ToProto(const PolicyAnswer& a, v1::PolicyAnswer* out) {
  const learning::Explanation& ex = a.explanation;
  out->set_state(ex.state);
  out->set_visited(ex.visited);
  for (int b : ex.bins) out->add_bins(b);
  for (ActionId m : ex.memory) out->add_memory(static_cast<int>(m));
  for (size_t i = 0; i < a.actions.size(); ++i) {
    auto* av = out->add_actions();
    SetAction(a.actions[i], av->mutable_action());
    if (i < ex.q.size()) av->set_q(ex.q[i]);
    if (i < ex.probabilities.size()) av->set_probability(ex.probabilities[i]);
  }
  SetAction(ex.greedy, out->mutable_greedy());
  for (const RewardEntryInfo& e : a.rewards) ToProto(e, out->add_rewards());
  out->set_explanation(ex.text);
}

void ToProto(const RewardEntryInfo& info, v1::RewardEntry* out) {
  const learning::RewardEntry& e = info.entry;
  out->set_id(e.id);
  out->set_kind(ToProto(e.kind));
  out->set_keyed_on_transition(e.keyed_on_transition);
  out->set_state(e.key.state);
  out->set_previous_state(e.key.previous);
  out->set_action_id(info.action_id);
  out->set_remote_control(e.remote_control);
  out->set_positive(e.positive);
  out->set_negative(e.negative);
  out->set_reward(e.reward);
}

void ToProto(const AmbiguityList& list, v1::ListAmbiguitiesReply* out) {
  for (const AmbiguityInfo& info : list.ambiguities) {
    const learning::AmbiguityReport& r = info.report;
    auto* a = out->add_ambiguities();
    ToProto(info.entry, a->mutable_entry());
    for (int b : r.bins) a->add_bins(b);
    for (ActionId m : r.memory) SetAction(m, a->add_memory());
    a->set_praised(r.praised);
    a->set_scolded(r.scolded);
    const auto history = [](const learning::JudgedHistory& h, v1::JudgedHistory* to) {
      to->set_episode(h.episode);
      for (ActionId id : h.actions) SetAction(id, to->add_actions());
    };
    history(r.praised_history, a->mutable_praised_history());
    history(r.scolded_history, a->mutable_scolded_history());
    for (const learning::SensorSeparation& s : r.sensors) {
      auto* to = a->add_sensors();
      to->set_sensor(s.name);
      to->set_previous_frame(s.previous_frame);
      to->set_praised_min(s.praised_min);
      to->set_praised_max(s.praised_max);
      to->set_scolded_min(s.scolded_min);
      to->set_scolded_max(s.scolded_max);
      to->set_order(static_cast<v1::SensorSeparation::Order>(s.order));
      to->set_edge(s.edge);
      to->set_margin(s.margin);
    }
    if (r.best >= 0) {
      const learning::SensorSeparation& best = r.sensors[r.best];
      a->set_best_sensor(best.name);
      a->set_best_previous_frame(best.previous_frame);
      a->set_suggested_edge(best.edge);
    }
    a->set_explanation(r.text);
  }
  out->set_judgements(list.judgements);
  out->set_skipped(list.skipped);
}

}  // namespace aibo::server
