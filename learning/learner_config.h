// LearnerConfig: everything that defines a learner - its state space, algorithm,
// policy and reward model - and the factory that builds one.
//
// ValidateConfig names the offending field; MakeLearner refuses an invalid config.
#ifndef AIBO_LEARNING_LEARNER_CONFIG_H_
#define AIBO_LEARNING_LEARNER_CONFIG_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "learning/actions.h"
#include "learning/clock.h"
#include "learning/eligibility_traces.h"
#include "learning/feedback_delay.h"
#include "learning/learner.h"
#include "learning/policy.h"
#include "learning/reward_model.h"
#include "learning/state_space.h"

namespace aibo::learning {

enum class Algorithm : uint8_t { kWatkinsQ = 0, kSarsa = 1 };
std::string_view AlgorithmName(Algorithm algorithm);
StatusOr<Algorithm> AlgorithmFromName(std::string_view name);

// Which learner: ours, or the context-free preference baseline (what the thesis
// describes AIBO Explorer doing).
enum class LearnerKind : uint8_t { kTd = 0, kPreference = 1 };

struct TdParams {
  Algorithm algorithm = Algorithm::kWatkinsQ;
  double alpha = 0.3;   // learning rate
  double gamma = 0.95;  // discount
  double lambda = 0.9;  // trace decay
  TraceOptions traces;
  int instant_replays = 1;  // replays of a taught transition (0 disables)
  float initial_q = 0.0f;
};

struct PreferenceParams {
  double step = 0.5;  // weight change per praise or scolding
};

struct LearnerConfig {
  LearnerKind kind = LearnerKind::kTd;
  std::vector<SensorSpec> sensors;
  ActionSet actions;
  int memory_length = 3;
  TdParams td;
  PolicyParams policy;
  RewardOptions reward;
  PreferenceParams preference;
  // Sensors along which a state that has learnt nothing borrows its neighbours'
  // values (the td learner only; empty: it keeps the initial value). Such a
  // state - no row, or a row still all at the initial value - is valued, for
  // choosing, explaining and bootstrapping, as the mean of the learnt rows of
  // the states one bin away along one of these sensors, with every other bin and
  // the memory the same; the row the learner creates there starts from that
  // mean. A learnt state is never changed by its neighbours. Needs mixed-radix
  // keys (StateSpace::hashed() false).
  std::vector<std::string> fill_unvisited;
  // Beyond the thesis: in a state where the person has commanded an action, an
  // action that neither the person nor the robot has taken there (its value
  // still the initial one) is valued below every action that was: at the
  // lowest of them (or the initial value) minus r_rc, wherever the learner
  // reads the state's values. Scolding a taught action then leaves the robot
  // with the taught actions to choose from, not the untried ones. The person
  // can still teach a new action there. Needs reward.rc_key kTransition (the
  // entries that say where a command was given).
  bool untried_below_taught = false;
  // Beyond the thesis (the td learner only): how late the person's praise and
  // scolding come after the step they judge (FeedbackDelay). Off: they judge
  // the step at which they arrive. A person's property, not a learning one: no
  // profile fixes it. Measured on LearnerOptions::clock; a learner without a
  // clock credits no delay.
  FeedbackDelay feedback_delay;
};

// OK, or INVALID_ARGUMENT naming the field: "td.alpha must be in (0, 1], got 1.5".
Status ValidateConfig(const LearnerConfig& config);

// What ValidateConfig cannot check without the state space built from
// config.sensors, config.actions and config.memory_length: fill_unvisited
// needs mixed-radix keys. OK or INVALID_ARGUMENT. MakeLearner checks both.
Status ValidateConfigForSpace(const LearnerConfig& config, const StateSpace& space);

struct LearnerOptions {
  uint64_t seed = 1;
  const Clock* clock = nullptr;  // not owned; null stamps transitions with 0
  size_t reserve_states = 0;     // Q-table capacity to allocate up front
  // Q-table growth past this many bytes fails with RESOURCE_EXHAUSTED; 0: none.
  size_t max_table_bytes = 0;
};

StatusOr<std::unique_ptr<Learner>> MakeLearner(const LearnerConfig& config,
                                               const LearnerOptions& options);

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_LEARNER_CONFIG_H_
