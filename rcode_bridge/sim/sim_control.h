// SimControl: the one shared owner of a simulated World, and its control API.
//
// The R-CODE server, scripted runs and the gRPC SimWorld service
// (sim_world_service.h) all reach the world through a SimControl. It decides
// how simulated time relates to real time: at speed N the world runs N
// simulated seconds per real second; at max speed (speed 0) time moves only
// when the client reads something, and then at once to the end of the pending
// actions, so an action completes as soon as the client polls.
//
// Lockstep (max speed only) is for a scripted person who judges each step
// before the robot takes the next: while it is on, the pending actions are
// held (reads see them unfinished, Wait stays above 0, time stands still)
// until Lockstep releases them; the next read then finishes them. A read with
// nothing pending idles as usual. A release is for the actions pending when it
// was given: when they go without finishing (STOP, Reset) it goes with them.
//
// The control methods map one to one onto a SimWorld service (Say, Touch,
// PlaceBall, RemoveBall, Reset, SetNoise, SetBusyLab, GetGroundTruth,
// Lockstep): plain request values in, Status or StatusOr out.
//
// Thread-safety: thread-safe; every method takes an internal mutex.
#ifndef AIBO_RCODE_BRIDGE_SIM_SIM_CONTROL_H_
#define AIBO_RCODE_BRIDGE_SIM_SIM_CONTROL_H_

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>

#include "common/mutex.h"
#include "common/status.h"
#include "rcode_bridge/sim/world.h"

namespace aibo::sim {

struct SimControlOptions {
  // Simulated seconds per real second; 0 = as fast as possible.
  double speed = 1.0;
  // The real clock; tests swap in a fake one.
  std::function<std::chrono::steady_clock::time_point()> now = [] {
    return std::chrono::steady_clock::now();
  };
  // At max speed, the simulated time a read takes when no action is pending,
  // so "do nothing" still lets the lab move on.
  SimMillis idle_read_ms = 100;
};

enum class TouchKind { kHeadPat, kHeadHit, kBackPress };

struct LockstepState {
  bool enabled = false;
  bool action_held = false;  // actions are pending and not released
  bool released = false;     // actions are released, to finish at the next read
  uint64_t completions = 0;  // released actions finished since lockstep began
  SimMillis sim_time_ms = 0;
};

struct ResetRequest {
  std::optional<Pose> robot_pose = std::nullopt;  // default: the start pose
  bool reset_yard = false;  // also put the ball back where it started
};

class SimControl {
 public:
  // REQUIRES: options.speed >= 0 and finite.
  SimControl(WorldOptions world_options, SimControlOptions options = {});

  SimControl(const SimControl&) = delete;
  SimControl& operator=(const SimControl&) = delete;

  // --- The SimWorld control API ---

  // Errors: INVALID_ARGUMENT unless 0 <= voice_id <= 69.
  Status Say(int voice_id);
  Status Touch(TouchKind kind);
  // Errors: INVALID_ARGUMENT for non-finite coordinates.
  Status PlaceBall(Point p);
  Status RemoveBall();
  // Errors: INVALID_ARGUMENT for a non-finite pose.
  Status Reset(const ResetRequest& request);
  // Errors: INVALID_ARGUMENT for a negative or non-finite level.
  Status SetNoise(const NoiseOptions& noise);
  // Errors: INVALID_ARGUMENT for a negative or non-finite rate.
  Status SetBusyLab(const BusyLabOptions& busy_lab);
  // GroundTruth::action_held tells whether lockstep holds an action.
  StatusOr<GroundTruth> GetGroundTruth();
  // Turns lockstep on, releasing the actions held now when `release`, or off
  // (actions finish freely again). Errors: FAILED_PRECONDITION unless at max
  // speed.
  StatusOr<LockstepState> Lockstep(bool enabled, bool release);

  // --- For the R-CODE server ---

  // Runs fn(World&) under the lock, after bringing simulated time up to now.
  template <typename F>
  auto WithWorld(F&& fn) {
    MutexLock lock(&mu_);
    SyncLocked();
    const DropStaleRelease drop{this};
    return fn(world_);
  }

  // As WithWorld, for statements that read the robot: at max speed, first
  // finishes the pending actions (or idles idle_read_ms when there are none).
  template <typename F>
  auto WithWorldForRead(F&& fn) {
    MutexLock lock(&mu_);
    SyncLocked();
    if (max_speed()) CatchUpLocked();
    const DropStaleRelease drop{this};
    return fn(world_);
  }

  bool max_speed() const { return options_.speed == 0.0; }

 private:
  void SyncLocked() REQUIRES(mu_);
  void CatchUpLocked() REQUIRES(mu_);
  LockstepState LockstepLocked() const REQUIRES(mu_);
  // A release whose actions went unfinished (STOP, Reset) is void. Lives
  // inside a MutexLock's scope, which the analysis cannot see through.
  struct DropStaleRelease {
    SimControl* c;
    ~DropStaleRelease() NO_THREAD_SAFETY_ANALYSIS {
      if (c->world_.pending_actions() == 0) c->released_ = false;
    }
  };

  const SimControlOptions options_;
  const std::chrono::steady_clock::time_point start_;
  Mutex mu_;
  World world_ GUARDED_BY(mu_);
  bool lockstep_ GUARDED_BY(mu_) = false;
  bool released_ GUARDED_BY(mu_) = false;
  uint64_t completions_ GUARDED_BY(mu_) = 0;
};

}  // namespace aibo::sim

#endif  // AIBO_RCODE_BRIDGE_SIM_SIM_CONTROL_H_
