#include "rcode_bridge/sim/sim_world_service.h"

#include <array>
#include <cctype>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <utility>

#include "common/grpc_status.h"

namespace aibo::sim {

namespace {

constexpr double kMmPerM = 1000.0;
constexpr double kRadPerDeg = std::numbers::pi / 180.0;
constexpr int kMaxVoiceId = 69;

struct Phrase {
  std::string_view text;
  int voice_id;
};
constexpr std::array<Phrase, 5> kPhrases = {{
    {"good aibo!", 20},
    {"that's right!", 21},
    {"don't do that!", 22},
    {"that's wrong!", 23},
    {"go ahead!", 37},
}};

std::string Num(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

Status NotFinite(std::string_view field, double v) {
  return InvalidArgumentError(std::string(field) + ": must be finite, got " + Num(v));
}

// INVALID_ARGUMENT unless v is finite and >= 0.
Status CheckNonNegative(std::string_view field, double v) {
  if (!std::isfinite(v)) return NotFinite(field, v);
  if (v < 0)
    return InvalidArgumentError(std::string(field) + ": must be >= 0, got " + Num(v));
  return Status::Ok();
}

// INVALID_ARGUMENT unless 0 <= v_m <= limit_mm / 1000.
Status CheckInYard(std::string_view field, double v_m, double limit_mm) {
  if (!std::isfinite(v_m)) return NotFinite(field, v_m);
  if (v_m < 0 || v_m * kMmPerM > limit_mm) {
    return InvalidArgumentError(std::string(field) + ": " + Num(v_m) +
                                " m is outside the yard (0.." + Num(limit_mm / kMmPerM) +
                                " m)");
  }
  return Status::Ok();
}

grpc::ServerUnaryReactor* Finish(grpc::CallbackServerContext* context, const Status& s) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(ToGrpcStatus(s));
  return reactor;
}

}  // namespace

std::optional<int> VoiceIdForPhrase(std::string_view phrase) {
  while (!phrase.empty() && std::isspace(static_cast<unsigned char>(phrase.front()))) {
    phrase.remove_prefix(1);
  }
  while (!phrase.empty() && std::isspace(static_cast<unsigned char>(phrase.back()))) {
    phrase.remove_suffix(1);
  }
  std::string lower(phrase);
  for (char& c : lower)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const Phrase& p : kPhrases) {
    if (p.text == lower) return p.voice_id;
  }
  return std::nullopt;
}

SimWorldService::SimWorldService(SimControl* control) : control_(control) {}

Status SimWorldService::FillReply(Status status, aibo::v1::SimReply* reply) {
  if (!status.ok()) return status;
  auto truth = control_->GetGroundTruth();
  if (!truth.ok()) return truth.status();
  reply->set_sim_time_s(static_cast<double>(truth->sim_time_ms) / 1000.0);
  return status;
}

grpc::ServerUnaryReactor* SimWorldService::Say(grpc::CallbackServerContext* context,
                                               const aibo::v1::SayRequest* request,
                                               aibo::v1::SimReply* reply) {
  int voice_id = 0;
  switch (request->what_case()) {
    case aibo::v1::SayRequest::kVoiceId:
      voice_id = request->voice_id();
      if (voice_id < 0 || voice_id > kMaxVoiceId) {
        return Finish(context,
                      InvalidArgumentError("voice_id: " + std::to_string(voice_id) +
                                           " is outside 0..69"));
      }
      break;
    case aibo::v1::SayRequest::kPhrase: {
      const auto id = VoiceIdForPhrase(request->phrase());
      if (!id) {
        std::string known;
        for (const Phrase& p : kPhrases) {
          known += known.empty() ? "" : ", ";
          known += "\"" + std::string(p.text) + "\"";
        }
        return Finish(context, InvalidArgumentError(
                                   "phrase: unknown phrase \"" + request->phrase() +
                                   "\" (known: " + known + "; or send voice_id)"));
      }
      voice_id = *id;
      break;
    }
    case aibo::v1::SayRequest::WHAT_NOT_SET:
      return Finish(context, InvalidArgumentError("what: set voice_id or phrase"));
  }
  return Finish(context,
                FillReply(control_->Say(voice_id).WithContext("voice_id"), reply));
}

grpc::ServerUnaryReactor* SimWorldService::Touch(grpc::CallbackServerContext* context,
                                                 const aibo::v1::TouchRequest* request,
                                                 aibo::v1::SimReply* reply) {
  // duration_s is validated but has no effect: the touch sensors latch.
  if (Status s = CheckNonNegative("duration_s", request->duration_s()); !s.ok()) {
    return Finish(context, s);
  }
  TouchKind kind;
  switch (request->where()) {
    case aibo::v1::TouchRequest::WHERE_HEAD:
      kind = TouchKind::kHeadPat;
      break;
    case aibo::v1::TouchRequest::WHERE_BACK:
      kind = TouchKind::kBackPress;
      break;
    case aibo::v1::TouchRequest::WHERE_CHIN:
      return Finish(context, Status(StatusCode::kUnimplemented,
                                    "where: WHERE_CHIN is not simulated (ERS-210 sim "
                                    "has head and back sensors only)"));
    default:
      return Finish(context, InvalidArgumentError("where: unknown touch location " +
                                                  std::to_string(request->where()) +
                                                  " (use WHERE_HEAD or WHERE_BACK)"));
  }
  return Finish(context, FillReply(control_->Touch(kind), reply));
}

grpc::ServerUnaryReactor* SimWorldService::PlaceBall(
    grpc::CallbackServerContext* context, const aibo::v1::PlaceBallRequest* request,
    aibo::v1::SimReply* reply) {
  if (!request->has_position()) {
    return Finish(context, InvalidArgumentError("position: required"));
  }
  const YardOptions yard = control_->WithWorld([](World& w) { return w.options().yard; });
  const aibo::v1::Vec2& p = request->position();
  for (const Status& s : {CheckInYard("position.x_m", p.x_m(), yard.width_mm),
                          CheckInYard("position.y_m", p.y_m(), yard.depth_mm)}) {
    if (!s.ok()) return Finish(context, s);
  }
  const aibo::v1::Vec2& v = request->velocity();
  if (!std::isfinite(v.x_m())) return Finish(context, NotFinite("velocity.x_m", v.x_m()));
  if (!std::isfinite(v.y_m())) return Finish(context, NotFinite("velocity.y_m", v.y_m()));
  if (v.x_m() != 0.0 || v.y_m() != 0.0) {
    return Finish(context,
                  Status(StatusCode::kUnimplemented,
                         "velocity: a rolling ball is not simulated; send zero"));
  }
  const Point mm{p.x_m() * kMmPerM, p.y_m() * kMmPerM};
  return Finish(context,
                FillReply(control_->PlaceBall(mm).WithContext("position"), reply));
}

grpc::ServerUnaryReactor* SimWorldService::RemoveBall(
    grpc::CallbackServerContext* context, const aibo::v1::RemoveBallRequest* /*request*/,
    aibo::v1::SimReply* reply) {
  return Finish(context, FillReply(control_->RemoveBall(), reply));
}

grpc::ServerUnaryReactor* SimWorldService::Reset(grpc::CallbackServerContext* context,
                                                 const aibo::v1::ResetRequest* request,
                                                 aibo::v1::SimReply* reply) {
  if (request->seed() != 0) {
    return Finish(context,
                  Status(StatusCode::kUnimplemented,
                         "seed: reseeding a running sim is not supported; send 0 "
                         "(restart aibo-sim with --seed instead)"));
  }
  sim::ResetRequest reset;
  reset.reset_yard = !request->keep_ball();
  return Finish(context, FillReply(control_->Reset(reset), reply));
}

grpc::ServerUnaryReactor* SimWorldService::SetNoise(
    grpc::CallbackServerContext* context, const aibo::v1::SetNoiseRequest* request,
    aibo::v1::SimReply* reply) {
  const double sensor = request->sensor_noise();
  const double motion = request->motion_noise();
  const double voice = request->voice_error_rate();
  for (const Status& s : {CheckNonNegative("sensor_noise", sensor),
                          CheckNonNegative("motion_noise", motion),
                          CheckNonNegative("voice_error_rate", voice)}) {
    if (!s.ok()) return Finish(context, s);
  }
  if (voice > 1.0) {
    return Finish(context, InvalidArgumentError(
                               "voice_error_rate: must be in 0..1, got " + Num(voice)));
  }
  if (voice != 0.0) {
    return Finish(context, Status(StatusCode::kUnimplemented,
                                  "voice_error_rate: misheard voices are not simulated; "
                                  "send 0"));
  }
  // Factors of the default levels, as the --noise flag: 0 exact, 1 default.
  const NoiseOptions defaults;
  const NoiseOptions s = defaults.Scaled(sensor);
  const NoiseOptions m = defaults.Scaled(motion);
  NoiseOptions noise;
  noise.distance_sigma_mm = s.distance_sigma_mm;
  noise.ball_distance_sigma = s.ball_distance_sigma;
  noise.ball_angle_sigma_deg = s.ball_angle_sigma_deg;
  noise.brightness_sigma = s.brightness_sigma;
  noise.walk_slip_sigma = m.walk_slip_sigma;
  noise.walk_drift_sigma_deg = m.walk_drift_sigma_deg;
  noise.turn_sigma = m.turn_sigma;
  return Finish(context, FillReply(control_->SetNoise(noise), reply));
}

grpc::ServerUnaryReactor* SimWorldService::GetGroundTruth(
    grpc::CallbackServerContext* context, const aibo::v1::GroundTruthRequest* /*request*/,
    aibo::v1::GroundTruth* reply) {
  const auto truth = control_->GetGroundTruth();
  if (!truth.ok()) return Finish(context, truth.status());
  const GroundTruth& g = *truth;
  aibo::v1::Pose* pose = reply->mutable_pose();
  pose->set_x_m(g.pose.x_mm / kMmPerM);
  pose->set_y_m(g.pose.y_mm / kMmPerM);
  pose->set_heading_rad(g.pose.heading_deg * kRadPerDeg);
  pose->set_head_pan_rad(g.head_pan_deg * kRadPerDeg);
  pose->set_head_tilt_rad(g.head_tilt_deg * kRadPerDeg);
  reply->set_posture(std::string(PostureName(g.posture)));
  // collisions stays empty: the world counts the walks a wall stopped, it does
  // not name what was touched.
  if (g.running_action)
    reply->set_running_action(std::string(ActionKindName(*g.running_action)));
  reply->set_ball_present(g.ball_present);
  reply->set_ball_visible(g.ball_visible);
  if (g.ball_present) {
    reply->mutable_ball()->set_x_m(g.ball.x_mm / kMmPerM);
    reply->mutable_ball()->set_y_m(g.ball.y_mm / kMmPerM);
  }
  reply->set_sim_time_s(static_cast<double>(g.sim_time_ms) / 1000.0);
  reply->set_action_held(g.action_held);
  return Finish(context, Status::Ok());
}

grpc::ServerUnaryReactor* SimWorldService::Lockstep(
    grpc::CallbackServerContext* context, const aibo::v1::LockstepRequest* request,
    aibo::v1::LockstepReply* reply) {
  const StatusOr<LockstepState> state =
      control_->Lockstep(request->enabled(), request->release());
  if (!state.ok()) return Finish(context, state.status());
  reply->set_sim_time_s(static_cast<double>(state->sim_time_ms) / 1000.0);
  reply->set_enabled(state->enabled);
  reply->set_action_held(state->action_held);
  reply->set_released(state->released);
  reply->set_completions(state->completions);
  return Finish(context, Status::Ok());
}

}  // namespace aibo::sim
