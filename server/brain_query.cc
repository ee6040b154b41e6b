// Brain: status, learner parameters, policy queries, reward entries, episodes.
#include "aibo/v1/control.pb.h"
#include "aibo/v1/policy.pb.h"
#include "server/brain.h"
#include "server/proto_convert.h"

namespace aibo::server {

using learning::ActionId;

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
  AIBO_RETURN_IF_ERROR(
      RefuseWhileDreaming("id: deleting reward entry " + std::to_string(id)));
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

}  // namespace aibo::server
