// SimWorldService: the gRPC aibo.v1.SimWorld control service of aibo-sim, a thin
// adapter from the wire (metres, radians, seconds) onto SimControl (millimetres,
// degrees, milliseconds). Scenario runners and tests use it to act as the people
// in the yard and to read the ground truth.
//
// Every method validates its request before touching the world and answers
// INVALID_ARGUMENT with a message that starts with the offending field, e.g.
// "position.x_m: 2.1 m is outside the yard (0..1.5 m)". Requests the simulator
// cannot model (a rolling ball, reseeding, a chin touch, misheard voices) get
// UNIMPLEMENTED, again naming the field.
//
// Include only where the service is built (sim_world_server.cc, tests): this
// header pulls in the generated gRPC code. Everything else uses
// sim_world_server.h.
//
// Thread-safety: thread-safe; the methods run on gRPC's threads and reach the
// world only through the (locked) SimControl.
#ifndef AIBO_RCODE_BRIDGE_SIM_SIM_WORLD_SERVICE_H_
#define AIBO_RCODE_BRIDGE_SIM_SIM_WORLD_SERVICE_H_

#include <optional>
#include <string_view>

#include "aibo/v1/sim.grpc.pb.h"
#include "rcode_bridge/sim/sim_control.h"

namespace aibo::sim {

// The voice id the simulator hears for a phrase (case and surrounding blanks
// ignored), e.g. "Good AIBO!" -> 20; nullopt for a phrase it does not know.
// The table follows deploy/actions-ers210.toml ("Go ahead!" = 37 is the one id
// the thesis gives).
std::optional<int> VoiceIdForPhrase(std::string_view phrase);

class SimWorldService final : public aibo::v1::SimWorld::CallbackService {
 public:
  // control: not owned, must outlive the service.
  explicit SimWorldService(SimControl* control);

  grpc::ServerUnaryReactor* Say(grpc::CallbackServerContext* context,
                                const aibo::v1::SayRequest* request,
                                aibo::v1::SimReply* reply) override;
  grpc::ServerUnaryReactor* Touch(grpc::CallbackServerContext* context,
                                  const aibo::v1::TouchRequest* request,
                                  aibo::v1::SimReply* reply) override;
  grpc::ServerUnaryReactor* PlaceBall(grpc::CallbackServerContext* context,
                                      const aibo::v1::PlaceBallRequest* request,
                                      aibo::v1::SimReply* reply) override;
  grpc::ServerUnaryReactor* RemoveBall(grpc::CallbackServerContext* context,
                                       const aibo::v1::RemoveBallRequest* request,
                                       aibo::v1::SimReply* reply) override;
  grpc::ServerUnaryReactor* Reset(grpc::CallbackServerContext* context,
                                  const aibo::v1::ResetRequest* request,
                                  aibo::v1::SimReply* reply) override;
  grpc::ServerUnaryReactor* SetNoise(grpc::CallbackServerContext* context,
                                     const aibo::v1::SetNoiseRequest* request,
                                     aibo::v1::SimReply* reply) override;
  grpc::ServerUnaryReactor* GetGroundTruth(grpc::CallbackServerContext* context,
                                           const aibo::v1::GroundTruthRequest* request,
                                           aibo::v1::GroundTruth* reply) override;
  grpc::ServerUnaryReactor* Lockstep(grpc::CallbackServerContext* context,
                                     const aibo::v1::LockstepRequest* request,
                                     aibo::v1::LockstepReply* reply) override;

 private:
  // Fills reply->sim_time_s after a successful call.
  Status FillReply(Status status, aibo::v1::SimReply* reply);

  SimControl* const control_;
};

}  // namespace aibo::sim

#endif  // AIBO_RCODE_BRIDGE_SIM_SIM_WORLD_SERVICE_H_
