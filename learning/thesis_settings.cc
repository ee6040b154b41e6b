#include "learning/thesis_settings.h"

#include <cstdlib>

namespace aibo::learning {
namespace {

// The settings below are constants known to be valid; a failure is a bug here.
template <typename T>
T Must(StatusOr<T> v) {
  if (!v.ok()) std::abort();
  return std::move(v).value();
}

SensorSpec Sensor(const char* name, Discretizer d) {
  return SensorSpec{name, std::move(d), {}};
}

SensorSpec Masked(const char* name, Discretizer d, int preset) {
  return SensorSpec{name, std::move(d), SensorMask{"Pink_Ball", 0, preset}};
}

}  // namespace

LearnerConfig LearningTestConfig() {
  LearnerConfig c;
  c.sensors = {
      Sensor("Distance", Must(Discretizer::EqualWidth(100, 900, 3))),
      Sensor("Pink_Ball_D", Must(Discretizer::EqualWidth(33, 1094, 3))),
      Sensor("Pink_Ball_H", Must(Discretizer::EqualWidth(-20, 21, 3))),
      Sensor("Pink_Ball_V", Must(Discretizer::EqualWidth(-26, 26, 3))),
      Sensor("Pink_Ball", Must(Discretizer::Integer(0, 1))),
      Sensor("Head_Tilt", Must(Discretizer::EqualWidth(-90, 90, 3))),
      Sensor("Head_Pan", Must(Discretizer::EqualWidth(-82, 43, 3))),
  };
  c.actions = Must(ActionSet::Create(
      {ActionId::kDoNothing, ActionId::kWalkForward, ActionId::kWalkBackward,
       ActionId::kTurnRight, ActionId::kTurnLeft, ActionId::kLookDown, ActionId::kLookUp,
       ActionId::kLookRight, ActionId::kLookLeft, ActionId::kWalkForwardLeft,
       ActionId::kWalkForwardRight, ActionId::kSitDown, ActionId::kLieDown}));
  c.memory_length = 2;
  c.td.alpha = 0.4;
  c.policy.beta = 9.0;
  c.reward.remote_control_reward = 0.1;
  c.td.instant_replays = 0;  // instant learning came after this test
  return c;
}

LearnerConfig BehaviourSequenceConfig() {
  LearnerConfig c;
  c.sensors = {Sensor("Pink_Ball", Must(Discretizer::Integer(0, 1)))};
  c.actions = ActionSet();
  c.memory_length = 3;
  c.td.alpha = 0.3;
  c.policy.beta = 50.0;
  c.reward.remote_control_reward = 0.1;
  return c;
}

LearnerConfig AndysTestConfig(int memory_length) {
  LearnerConfig c;
  c.sensors = {
      Sensor("Pink_Ball", Must(Discretizer::Integer(0, 1))),
      Masked("Pink_Ball_D", Must(Discretizer::Edges(33, 1094, {300, 565, 830})), 3),
      Masked("Pink_Ball_H", Must(Discretizer::EqualWidth(-20, 21, 3)), 1),
      Sensor("AU_Voice_ID", Must(Discretizer::ValueMap({{37, 1}}, 0, 2))),
      Sensor("Distance", Must(Discretizer::Edges(100, 900, {300, 500, 700}))),
  };
  c.actions = ActionSet();
  c.memory_length = memory_length;
  c.td.alpha = 0.3;
  c.policy.beta = 50.0;
  c.reward.remote_control_reward = 0.2;
  return c;
}

}  // namespace aibo::learning
