#include "learning/learner_config.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "learning/preference_learner.h"
#include "learning/td_learner.h"

namespace aibo::learning {
namespace {

Status Range(std::string_view field, double v, double lo, double hi, bool lo_open) {
  const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
  if (ok) return Status::Ok();
  std::ostringstream m;
  m << field << " must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "], got "
    << v;
  return InvalidArgumentError(m.str());
}

}  // namespace

std::string_view AlgorithmName(Algorithm algorithm) {
  return algorithm == Algorithm::kSarsa ? "sarsa_lambda" : "q_lambda";
}

StatusOr<Algorithm> AlgorithmFromName(std::string_view name) {
  if (name == "q_lambda" || name == "watkins_q_lambda") return Algorithm::kWatkinsQ;
  if (name == "sarsa_lambda") return Algorithm::kSarsa;
  return InvalidArgumentError("unknown algorithm '" + std::string(name) +
                              "' (expected q_lambda or sarsa_lambda)");
}

std::string_view ActionSourceName(ActionSource source) {
  switch (source) {
    case ActionSource::kPolicy:
      return "policy";
    case ActionSource::kPerson:
      return "person";
    case ActionSource::kReplay:
      return "replay";
  }
  return "policy";
}

std::string_view OutcomeName(Outcome outcome) {
  switch (outcome) {
    case Outcome::kNone:
      return "none";
    case Outcome::kSuccess:
      return "success";
    case Outcome::kFailure:
      return "failure";
    case Outcome::kAborted:
      return "aborted";
  }
  return "none";
}

StatusOr<StepResult> Learner::Observe(const SensorFrame& frame) {
  AIBO_ASSIGN_OR_RETURN(std::vector<double> raw, state_space().ValuesFromFrame(frame));
  return Observe(std::span<const double>(raw));
}

StatusOr<Choice> Learner::Choose() {
  Choice choice;
  AIBO_RETURN_IF_ERROR(ChooseInto(&choice));
  return choice;
}

Status ValidateConfig(const LearnerConfig& c) {
  AIBO_RETURN_IF_ERROR(Range("td.alpha", c.td.alpha, 0, 1, true));
  AIBO_RETURN_IF_ERROR(Range("td.gamma", c.td.gamma, 0, 1, false));
  AIBO_RETURN_IF_ERROR(Range("td.lambda", c.td.lambda, 0, 1, false));
  AIBO_RETURN_IF_ERROR(Range("td.traces.threshold", c.td.traces.threshold, 0, 1, true));
  if (c.td.traces.cap < 1 || c.td.traces.cap > 1000000) {
    return InvalidArgumentError("td.traces.cap must be in 1..1000000, got " +
                                std::to_string(c.td.traces.cap));
  }
  if (c.td.instant_replays < 0 || c.td.instant_replays > 100) {
    return InvalidArgumentError("td.instant_replays must be in 0..100, got " +
                                std::to_string(c.td.instant_replays));
  }
  AIBO_RETURN_IF_ERROR(Range("td.initial_q", c.td.initial_q, -1e6, 1e6, false));
  AIBO_RETURN_IF_ERROR(Range("policy.beta", c.policy.beta, 0, 1e6, false));
  AIBO_RETURN_IF_ERROR(Range("policy.epsilon", c.policy.epsilon, 0, 1, false));
  AIBO_RETURN_IF_ERROR(Range("reward.remote_control_reward",
                             c.reward.remote_control_reward, -1e3, 1e3, false));
  AIBO_RETURN_IF_ERROR(
      Range("reward.positive_reward", c.reward.positive_reward, -1e3, 1e3, false));
  AIBO_RETURN_IF_ERROR(
      Range("reward.negative_reward", c.reward.negative_reward, -1e3, 1e3, false));
  AIBO_RETURN_IF_ERROR(Range("preference.step", c.preference.step, 0, 1e3, true));
  AIBO_RETURN_IF_ERROR(Range("reward.final_prior", c.reward.final_prior, 0, 1e3, false));
  if (c.reward.final_value == FinalValue::kMean && !c.reward.resolve_by_evidence) {
    return InvalidArgumentError(
        "reward.final_value = mean values final entries by their evidence counts; it "
        "needs reward.resolve_by_evidence = true");
  }
  if (c.reward.count_passages && !c.reward.resolve_by_evidence) {
    return InvalidArgumentError(
        "reward.count_passages weighs passages against evidence counts; it needs "
        "reward.resolve_by_evidence = true");
  }
  if (c.reward.weigh_by_consistency &&
      (!c.reward.resolve_by_evidence || c.reward.final_value != FinalValue::kVerdict)) {
    return InvalidArgumentError(
        "reward.weigh_by_consistency weighs verdicts decided by evidence counts; it needs "
        "reward.resolve_by_evidence = true and final_value = verdict");
  }
  AIBO_RETURN_IF_ERROR(ValidateFeedbackDelay(c.feedback_delay, "feedback_delay_ms"));
  if (c.untried_below_taught && c.reward.rc_key != FinalKey::kTransition) {
    return InvalidArgumentError(
        "untried_below_taught needs reward.rc_key = transition: the remote-control "
        "entries of transitions say where the person commanded");
  }
  if (c.reward.confirm_finals < 0 || c.reward.confirm_finals > 1000) {
    return InvalidArgumentError("reward.confirm_finals must be in 0..1000, got " +
                                std::to_string(c.reward.confirm_finals));
  }
  if (c.memory_length < 0 || c.memory_length > ShortTermMemory::kMaxLength) {
    return InvalidArgumentError("memory_length must be in 0..10, got " +
                                std::to_string(c.memory_length));
  }
  for (size_t i = 0; i < c.fill_unvisited.size(); ++i) {
    const std::string& name = c.fill_unvisited[i];
    const bool known = std::any_of(c.sensors.begin(), c.sensors.end(),
                                   [&](const SensorSpec& s) { return s.name == name; });
    if (!known) {
      return InvalidArgumentError("fill_unvisited names '" + name +
                                  "', which is not one of the learner's sensors");
    }
    if (std::find(c.fill_unvisited.begin(), c.fill_unvisited.begin() + i, name) !=
        c.fill_unvisited.begin() + i) {
      return InvalidArgumentError("fill_unvisited names '" + name + "' twice");
    }
  }
  return Status::Ok();
}

Status ValidateConfigForSpace(const LearnerConfig& config, const StateSpace& space) {
  if (config.kind == LearnerKind::kTd && !config.fill_unvisited.empty() &&
      space.hashed()) {
    return InvalidArgumentError(
        "fill_unvisited needs state keys that fit 64 bits (the product of the sensors' "
        "bins and the memory's symbols); this state space hashes its keys, so a "
        "state's neighbours cannot be found");
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<Learner>> MakeLearner(const LearnerConfig& config,
                                               const LearnerOptions& options) {
  AIBO_RETURN_IF_ERROR(ValidateConfig(config));
  AIBO_ASSIGN_OR_RETURN(
      StateSpace space,
      StateSpace::Create(config.sensors, config.actions, config.memory_length));
  AIBO_RETURN_IF_ERROR(ValidateConfigForSpace(config, space));
  std::unique_ptr<Learner> learner;
  if (config.kind == LearnerKind::kPreference) {
    learner = std::make_unique<PreferenceLearner>(std::move(space), config, options);
  } else {
    learner = std::make_unique<TdLearner>(std::move(space), config, options);
  }
  return learner;
}

}  // namespace aibo::learning
