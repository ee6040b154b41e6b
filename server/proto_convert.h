// Conversions between the brain's values (server/brain_types.h) and the aibo.v1
// messages, for the service layer: whatever the brain takes from the wire and
// gives to it passes through here, so it is decided once what each field means.
// Pure functions; safe from any thread.
#ifndef AIBO_SERVER_PROTO_CONVERT_H_
#define AIBO_SERVER_PROTO_CONVERT_H_

#include "aibo/v1/control.pb.h"
#include "aibo/v1/events.pb.h"
#include "aibo/v1/policy.pb.h"
#include "aibo/v1/robot_link.pb.h"
#include "aibo/v1/teleop.pb.h"
#include "server/brain_types.h"

namespace aibo::server {

// What the wire brings. Values are taken as sent; the brain checks them.
BridgeEvent FromProto(const aibo::v1::BridgeMessage& message);
TeleopCommand FromProto(const aibo::v1::TeleopRequest& request);
ParamsChange FromProto(const aibo::v1::SetParamsRequest& request);
PolicyQuery FromProto(const aibo::v1::PolicyQuery& query);
DreamRequest FromProto(const aibo::v1::StartDreamingRequest& request);

// What goes out. Actions are named (Action.name) here.
aibo::v1::RobotCommand ToProto(const RobotCommand& command);
aibo::v1::TeleopUpdate ToProto(const TeleopUpdate& update);
aibo::v1::DreamProgress ToProto(const DreamProgress& progress);
aibo::v1::Event ToProto(const BrainEvent& event);
void ToProto(const StatusInfo& status, aibo::v1::StatusReply* out);
void ToProto(const ParamsInfo& params, aibo::v1::LearnerParams* out);
void ToProto(const PolicyAnswer& answer, aibo::v1::PolicyAnswer* out);
void ToProto(const RewardEntryInfo& entry, aibo::v1::RewardEntry* out);
void ToProto(const AmbiguityList& list, aibo::v1::ListAmbiguitiesReply* out);

}  // namespace aibo::server

#endif  // AIBO_SERVER_PROTO_CONVERT_H_
