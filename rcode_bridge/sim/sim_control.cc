#include "rcode_bridge/sim/sim_control.h"

#include <cmath>
#include <sstream>
#include <utility>

namespace aibo::sim {

namespace {

bool NonNegative(double v) { return std::isfinite(v) && v >= 0; }

}  // namespace

SimControl::SimControl(WorldOptions world_options, SimControlOptions options)
    : options_(std::move(options)),
      start_(options_.now()),
      world_(std::move(world_options)) {}

void SimControl::SyncLocked() {
  if (max_speed()) return;
  const double real_ms =
      std::chrono::duration<double, std::milli>(options_.now() - start_).count();
  const auto target = static_cast<SimMillis>(real_ms * options_.speed);
  if (target > world_.now_ms()) world_.Advance(target - world_.now_ms());
}

void SimControl::CatchUpLocked() {
  if (world_.pending_actions() > 0) {
    if (lockstep_) {
      if (!released_) return;  // held: the person has not judged yet
      released_ = false;
      ++completions_;
    }
    world_.RunUntilIdle();
  } else {
    world_.Advance(options_.idle_read_ms);
  }
}

Status SimControl::Say(int voice_id) {
  MutexLock lock(&mu_);
  SyncLocked();
  return world_.Say(voice_id);
}

Status SimControl::Touch(TouchKind kind) {
  MutexLock lock(&mu_);
  SyncLocked();
  switch (kind) {
    case TouchKind::kHeadPat:
      world_.PatHead();
      break;
    case TouchKind::kHeadHit:
      world_.HitHead();
      break;
    case TouchKind::kBackPress:
      world_.PressBack();
      break;
  }
  return Status::Ok();
}

Status SimControl::PlaceBall(Point p) {
  MutexLock lock(&mu_);
  SyncLocked();
  return world_.PlaceBall(p);
}

Status SimControl::RemoveBall() {
  MutexLock lock(&mu_);
  SyncLocked();
  world_.RemoveBall();
  return Status::Ok();
}

Status SimControl::Reset(const ResetRequest& request) {
  MutexLock lock(&mu_);
  SyncLocked();
  if (request.reset_yard) {
    // Validate the pose before touching the ball, so a bad request changes nothing.
    if (request.robot_pose) {
      const Pose& p = *request.robot_pose;
      if (!std::isfinite(p.x_mm) || !std::isfinite(p.y_mm) ||
          !std::isfinite(p.heading_deg)) {
        return InvalidArgumentError("robot pose is not finite");
      }
    }
    world_.ResetYard();
  }
  const DropStaleRelease drop{this};
  return world_.ResetRobot(request.robot_pose);
}

Status SimControl::SetNoise(const NoiseOptions& n) {
  for (const double v :
       {n.distance_sigma_mm, n.ball_distance_sigma, n.ball_angle_sigma_deg,
        n.walk_slip_sigma, n.walk_drift_sigma_deg, n.turn_sigma, n.brightness_sigma}) {
    if (!NonNegative(v))
      return InvalidArgumentError("noise levels must be finite and >= 0");
  }
  MutexLock lock(&mu_);
  SyncLocked();
  world_.SetNoise(n);
  return Status::Ok();
}

Status SimControl::SetBusyLab(const BusyLabOptions& b) {
  if (!NonNegative(b.ball_moves_per_minute) || !NonNegative(b.false_voices_per_minute)) {
    return InvalidArgumentError("busy-lab rates must be finite and >= 0");
  }
  MutexLock lock(&mu_);
  SyncLocked();
  world_.SetBusyLab(b);
  return Status::Ok();
}

StatusOr<GroundTruth> SimControl::GetGroundTruth() {
  MutexLock lock(&mu_);
  SyncLocked();
  GroundTruth g = world_.GetGroundTruth();
  g.action_held = LockstepLocked().action_held;
  return g;
}

StatusOr<LockstepState> SimControl::Lockstep(bool enabled, bool release) {
  if (!max_speed()) {
    std::ostringstream speed;
    speed << options_.speed;
    return FailedPreconditionError(
        "lockstep needs max speed (aibo-sim --speed max); this one runs at speed " +
        speed.str());
  }
  MutexLock lock(&mu_);
  if (enabled && !lockstep_) completions_ = 0;
  lockstep_ = enabled;
  if (!enabled) released_ = false;
  if (enabled && release && world_.pending_actions() > 0) released_ = true;
  return LockstepLocked();
}

LockstepState SimControl::LockstepLocked() const {
  return {.enabled = lockstep_,
          .action_held = lockstep_ && !released_ && world_.pending_actions() > 0,
          .released = released_,
          .completions = completions_,
          .sim_time_ms = world_.now_ms()};
}

}  // namespace aibo::sim
