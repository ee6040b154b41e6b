#include "learning/learner_profile.h"

#include <algorithm>
#include <array>
#include <vector>

namespace aibo::learning {

namespace {

// Every learning parameter by its [learner] name; the recommended profile
// fixes them all. fill_unvisited is not among them: it names sensors, which
// is the task's to say (ApplyProfile fills the default).
constexpr std::array<std::string_view, 20> kLearningKeys = {
    "algorithm",
    "alpha",
    "gamma",
    "lambda",
    "instant_replays",
    "policy",
    "beta",
    "epsilon",
    "r_rc",
    "final_key",
    "resolve_by_evidence",
    "skip_revisited_finals",
    "rc_key",
    "final_value",
    "final_prior",
    "confirm_finals",
    "finals_judge_commands",
    "untried_below_taught",
    "count_passages",
    "weigh_by_consistency",
};
// What the thesis set per test (5.2.3, 5.3.2, 5.4.2): not fixed by its profile.
constexpr std::array<std::string_view, 4> kThesisPerTest = {"alpha", "beta", "r_rc",
                                                            "instant_replays"};

// The thesis's mechanisms: every learning parameter but those it set per
// test, and no neighbour values.
const std::vector<std::string_view>& ThesisKeys() {
  static const std::vector<std::string_view> keys = [] {
    std::vector<std::string_view> k;
    for (std::string_view key : kLearningKeys) {
      if (std::find(kThesisPerTest.begin(), kThesisPerTest.end(), key) ==
          kThesisPerTest.end()) {
        k.push_back(key);
      }
    }
    k.push_back("fill_unvisited");
    k.push_back("feedback_delay_ms");
    return k;
  }();
  return keys;
}

}  // namespace

std::string_view LearnerProfileName(LearnerProfile profile) {
  switch (profile) {
    case LearnerProfile::kRecommended:
      return "recommended";
    case LearnerProfile::kThesis:
      return "thesis";
    case LearnerProfile::kCustom:
      break;
  }
  return "custom";
}

StatusOr<LearnerProfile> LearnerProfileFromName(std::string_view name) {
  for (LearnerProfile p :
       {LearnerProfile::kRecommended, LearnerProfile::kThesis, LearnerProfile::kCustom}) {
    if (name == LearnerProfileName(p)) return p;
  }
  return InvalidArgumentError("unknown profile '" + std::string(name) +
                              "' (recommended, thesis or custom)");
}

std::span<const std::string_view> LearnerProfileKeys(LearnerProfile profile) {
  switch (profile) {
    case LearnerProfile::kRecommended:
      return kLearningKeys;
    case LearnerProfile::kThesis:
      return ThesisKeys();
    case LearnerProfile::kCustom:
      break;
  }
  return {};
}

Status FixedByProfile(LearnerProfile profile, std::string_view key) {
  const auto keys = LearnerProfileKeys(profile);
  if (std::find(keys.begin(), keys.end(), key) == keys.end()) return Status::Ok();
  return InvalidArgumentError("learner." + std::string(key) + " is fixed by profile \"" +
                              std::string(LearnerProfileName(profile)) +
                              "\"; remove it, or set profile = \"custom\" to choose it");
}

std::vector<std::string> FillSensors(const LearnerConfig& config) {
  std::vector<std::string> out;
  for (const SensorSpec& s : config.sensors) {
    // A name given twice is the state space's error to report, not the fill's.
    if (std::find(out.begin(), out.end(), s.name) == out.end()) out.push_back(s.name);
  }
  return out;
}

void ApplyProfile(LearnerProfile profile,
                  const std::function<bool(std::string_view key)>& gave,
                  LearnerConfig* config) {
  if (profile == LearnerProfile::kCustom) return;
  TdParams& td = config->td;
  PolicyParams& policy = config->policy;
  RewardOptions& reward = config->reward;
  td.algorithm = Algorithm::kWatkinsQ;
  td.gamma = 0.95;
  td.lambda = 0.9;
  policy.kind = PolicyKind::kSoftmax;
  policy.epsilon = 0.1;
  reward.final_value = FinalValue::kVerdict;
  reward.final_prior = 1.0;
  if (profile == LearnerProfile::kThesis) {
    reward.final_key = FinalKey::kState;
    reward.rc_key = FinalKey::kState;
    reward.resolve_by_evidence = false;
    reward.skip_revisited_finals = false;
    reward.confirm_finals = 0;
    reward.finals_judge_commands = true;
    config->untried_below_taught = false;
    reward.count_passages = false;
    reward.weigh_by_consistency = false;
    config->fill_unvisited.clear();
    config->feedback_delay = FeedbackDelay{};
    // Section 5.3.2's values, where the configuration does not give the test's.
    if (!gave("alpha")) td.alpha = 0.3;
    if (!gave("beta")) policy.beta = 50.0;
    if (!gave("r_rc")) reward.remote_control_reward = 0.1;
    if (!gave("instant_replays")) td.instant_replays = 1;
    return;
  }
  td.alpha = 0.3;
  td.instant_replays = 1;
  policy.beta = 50.0;
  reward.remote_control_reward = 0.2;
  reward.final_key = FinalKey::kTransition;
  reward.rc_key = FinalKey::kTransition;
  reward.resolve_by_evidence = true;
  reward.skip_revisited_finals = true;
  reward.confirm_finals = 2;
  reward.finals_judge_commands = false;
  config->untried_below_taught = true;
  reward.count_passages = true;
  reward.weigh_by_consistency = true;
  if (!gave("feedback_delay_ms")) config->feedback_delay = kPersonDelay;
  if (!gave("fill_unvisited")) {
    // Neighbours need mixed-radix keys; a space too large for them (hashed
    // keys) fills nothing rather than being refused.
    StatusOr<StateSpace> space =
        StateSpace::Create(config->sensors, config->actions, config->memory_length);
    config->fill_unvisited.clear();
    if (space.ok() && !space->hashed()) config->fill_unvisited = FillSensors(*config);
  }
}

void ApplyDreamProfile(LearnerProfile profile, DreamOptions* options) {
  const DreamOptions own;
  options->rbf = own.rbf;
  options->rbf_width = own.rbf_width;
  options->fading_memory = own.fading_memory;
  options->fading_decay = own.fading_decay;
  options->fading_slots = own.fading_slots;
  options->model_replay = profile == LearnerProfile::kRecommended || own.model_replay;
}

std::span<const std::string_view> LearningParameterKeys() { return kLearningKeys; }

}  // namespace aibo::learning
