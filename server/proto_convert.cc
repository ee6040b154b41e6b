#include "server/proto_convert.h"

#include <cmath>
#include <string>

namespace aibo::server {

using learning::ActionId;
using learning::ActionSource;
using learning::Outcome;
using learning::RewardKind;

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

}  // namespace aibo::server
