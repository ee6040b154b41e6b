// Brain: status, learner parameters, policy queries, reward entries, episodes.
#include "server/brain.h"
#include "server/detail/sensor_values.h"

namespace aibo::server {

using learning::ActionId;

StatusInfo Brain::Summary() const {
  StatusInfo s;
  s.mode = mode_;
  s.robot_linked = robot_ != nullptr;
  if (robot_ != nullptr) s.robot_peer = robot_->peer();
  s.robot_lost = robot_lost_;
  s.episode = driver_->learner().episode();
  s.step = driver_->learner().step();
  const learning::QTable* q = driver_->learner().q_table();
  s.table_states = q != nullptr ? q->num_states() : 0;
  const learning::RewardModel& rm = driver_->learner().reward_model();
  s.remote_control_entries = rm.num_remote_control();
  s.positive_final_entries = rm.num_positive();
  s.negative_final_entries = rm.num_negative();
  s.person_consistency = rm.Consistency();
  s.repeated_judgements = rm.repeated_judgements();
  s.disagreements = rm.disagreements();
  s.lead_to_end = rm.LeadToEnd();
  s.store_health = driver_->Health();
  s.uptime_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  if (teleop_ != nullptr) s.teleop_holder = teleop_->peer();
  s.fingerprint = driver_->learner().Fingerprint();
  s.steps_total = steps_total_;
  return s;
}

ParamsInfo Brain::Params() const {
  ParamsInfo p;
  // The learner's own values: after a restart they are what the log recorded.
  if (std::optional<learning::LiveParams> live = driver_->learner().live_params()) {
    p.alpha = live->alpha;
    p.gamma = live->gamma;
    p.lambda = live->lambda;
    p.beta = live->beta;
    p.remote_control_reward = live->remote_control_reward;
  } else {
    p.beta = config_.policy.beta;
  }
  p.memory_length = config_.memory_length;
  static constexpr const char* kKinds[] = {"equal_width", "edges",     "log",
                                           "quantile",    "value_map", "integer"};
  for (const learning::SensorSpec& s : config_.sensors) {
    p.sensors.push_back(
        ParamsInfo::Sensor{s.name, kKinds[static_cast<int>(s.discretizer.kind())],
                           s.discretizer.Describe(), s.discretizer.radix()});
  }
  return p;
}

Status Brain::SetParams(const ParamsChange& p, Committed committed) {
  AIBO_RETURN_IF_ERROR(RefuseWhileDreaming("params"));
  if (p.sets_sensors) {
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
  if (p.alpha) next.td.alpha = *p.alpha;
  if (p.gamma) next.td.gamma = *p.gamma;
  if (p.lambda) next.td.lambda = *p.lambda;
  if (p.beta) next.policy.beta = *p.beta;
  if (p.remote_control_reward)
    next.reward.remote_control_reward = *p.remote_control_reward;
  if (p.memory_length) next.memory_length = *p.memory_length;
  Status valid = learning::ValidateConfig(next);
  if (!valid.ok()) return valid.WithContext("params");
  if (next.memory_length != config_.memory_length) {
    if (!p.reset_table) {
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

StatusOr<PolicyAnswer> Brain::Query(const PolicyQuery& query) {
  StatusOr<learning::Explanation> ex = learning::Explanation{};
  if (query.state_key.has_value()) {
    if (query.state.has_value()) {
      return InvalidArgumentError(
          "state_key: give a state by its key or by its sensors, "
          "not both");
    }
    ex = driver_->learner().Explain(*query.state_key);
    if (!ex.ok())
      return Status(ex.status().code(), "state_key: " + ex.status().message());
  } else if (query.state.has_value()) {
    std::vector<double> raw;
    AIBO_RETURN_IF_ERROR(ValuesFrom(driver_->learner().state_space(),
                                    query.state->sensors, "state.sensors", &raw));
    std::vector<ActionId> memory;
    for (int id : query.state->memory) {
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
  PolicyAnswer answer;
  const learning::ActionSet& actions = driver_->learner().actions();
  for (int i = 0; i < actions.size(); ++i) answer.actions.push_back(actions.at(i));
  for (const auto& e : ex->rewards)
    answer.rewards.push_back(RewardEntryInfo::Of(e, actions));
  answer.explanation = std::move(*ex);
  answer.explanation.rewards.clear();
  return answer;
}

std::vector<RewardEntryInfo> Brain::RewardEntries() const {
  std::vector<RewardEntryInfo> out;
  for (const auto& e : driver_->learner().reward_model().List()) {
    out.push_back(RewardEntryInfo::Of(e, driver_->learner().actions()));
  }
  return out;
}

Status Brain::DeleteRewardEntry(uint64_t id, Committed committed) {
  AIBO_RETURN_IF_ERROR(
      RefuseWhileDreaming("id: deleting reward entry " + std::to_string(id)));
  Status s = driver_->RemoveRewardEntry(id, OnCommit(std::move(committed)));
  if (!s.ok()) return Status(s.code(), "id: " + s.message());
  return Status::Ok();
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
