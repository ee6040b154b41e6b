// Conversions between the learning core's values and the aibo.v1 messages the
// brain sends and receives. Pure functions; safe from any thread.
#ifndef AIBO_SERVER_PROTO_CONVERT_H_
#define AIBO_SERVER_PROTO_CONVERT_H_

#include <google/protobuf/repeated_ptr_field.h>

#include <string_view>
#include <vector>

#include "aibo/v1/common.pb.h"
#include "common/status.h"
#include "learning/learner.h"

namespace aibo::server {

aibo::v1::ActionSource ToProto(learning::ActionSource s);
aibo::v1::RewardKind ToProto(learning::RewardKind k);
aibo::v1::Outcome ToProto(learning::Outcome o);

// Sets the action's id and name.
void SetAction(learning::ActionId id, aibo::v1::Action* out);

// A reward-model entry; its action is named through `actions`.
void FillEntry(const learning::RewardEntry& e, const learning::ActionSet& actions,
               aibo::v1::RewardEntry* out);

// Raw values in sensor order from named proto values; INVALID_ARGUMENT names
// the field and the sensor.
Status ValuesFrom(const learning::StateSpace& space,
                  const google::protobuf::RepeatedPtrField<aibo::v1::SensorValue>& values,
                  std::string_view field, std::vector<double>* raw);

}  // namespace aibo::server

#endif  // AIBO_SERVER_PROTO_CONVERT_H_
