// The world client: the seed's SimWorld calls to aibo-sim (lockstep, ground
// truth, the ball, resetting the world between episodes).
#include <algorithm>
#include <cmath>

#include "clients/teacher/detail/seed_run.h"
#include "common/grpc_status.h"

namespace aibo::teacher::detail {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

StatusOr<v1::LockstepReply> SeedRun::Lockstep(bool release) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::LockstepRequest req;
  req.set_enabled(true);
  req.set_release(release);
  v1::LockstepReply reply;
  AIBO_RETURN_IF_ERROR(FromGrpcStatus(world_->Lockstep(&ctx, req, &reply), "Lockstep"));
  return reply;
}

StatusOr<v1::GroundTruth> SeedRun::Truth() {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::GroundTruth g;
  AIBO_RETURN_IF_ERROR(
      FromGrpcStatus(world_->GetGroundTruth(&ctx, {}, &g), "GetGroundTruth"));
  return g;
}

WorldFacts SeedRun::FactsOf(const v1::GroundTruth& g) const {
  const double x = g.pose().x_m() * 1000, y = g.pose().y_m() * 1000;
  const World& w = s_.world;
  WorldFacts f;
  f.in_yard = x > 0 && x < w.yard_width_mm && y > 0 && y < w.yard_depth_mm;
  // A wall stops the body at its radius; touching it is a hit. The open side
  // (y = 0) has no wall.
  const double margin = w.body_radius_mm + 3.0;
  if (y > -w.body_radius_mm && y < w.yard_depth_mm + w.body_radius_mm) {
    f.wall_hit = std::abs(x) < margin || std::abs(w.yard_width_mm - x) < margin;
  }
  if (x > -w.body_radius_mm && x < w.yard_width_mm + w.body_radius_mm) {
    f.wall_hit = f.wall_hit || std::abs(w.yard_depth_mm - y) < margin;
  }
  return f;
}

Status SeedRun::PlaceBall(const BallPlacement& b) {
  auto place = [&](double x_mm, double y_mm) -> Status {
    grpc::ClientContext ctx;
    v1::PlaceBallRequest req;
    const World& w = s_.world;
    req.mutable_position()->set_x_m(std::clamp(x_mm, 50.0, w.yard_width_mm - 50.0) /
                                    1000);
    req.mutable_position()->set_y_m(std::clamp(y_mm, 50.0, w.yard_depth_mm - 50.0) /
                                    1000);
    v1::SimReply reply;
    return FromGrpcStatus(world_->PlaceBall(&ctx, req, &reply), "PlaceBall");
  };
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * rng_.Uniform(); };
  switch (b.kind) {
    case BallPlacement::Kind::kNone: {
      grpc::ClientContext ctx;
      v1::SimReply reply;
      return FromGrpcStatus(world_->RemoveBall(&ctx, {}, &reply), "RemoveBall");
    }
    case BallPlacement::Kind::kAt:
      return place(b.x_mm, b.y_mm);
    case BallPlacement::Kind::kAhead:
    case BallPlacement::Kind::kRandom: {
      AIBO_ASSIGN_OR_RETURN(v1::GroundTruth g, Truth());
      const double heading = g.pose().heading_rad();
      const double cx = g.pose().x_m() * 1000 + 100 * std::cos(heading);
      const double cy = g.pose().y_m() * 1000 + 100 * std::sin(heading);
      for (int attempt = 0; attempt < 200; ++attempt) {
        const double d = uniform(b.min_distance_mm, b.max_distance_mm);
        double bearing;
        if (b.kind == BallPlacement::Kind::kAhead) {
          bearing = heading + g.pose().head_pan_rad() +
                    uniform(b.min_angle_deg, b.max_angle_deg) * kPi / 180;
        } else {
          bearing = uniform(-kPi, kPi);
        }
        const double x = cx + d * std::cos(bearing), y = cy + d * std::sin(bearing);
        const World& w = s_.world;
        if (b.kind == BallPlacement::Kind::kRandom &&
            (x < 80 || y < 80 || x > w.yard_width_mm - 80 || y > w.yard_depth_mm - 80)) {
          continue;
        }
        AIBO_RETURN_IF_ERROR(place(x, y));
        if (!b.hidden) return Status::Ok();
        AIBO_ASSIGN_OR_RETURN(v1::GroundTruth after, Truth());
        if (!after.ball_visible()) return Status::Ok();
      }
      return FailedPreconditionError("ball placement '" + b.name +
                                     "': no position fits in 200 tries");
    }
  }
  return Status::Ok();
}

Status SeedRun::PrepareWorld(const BallPlacement* ball) {
  AIBO_RETURN_IF_ERROR(SetMode("idle"));
  {
    grpc::ClientContext ctx;
    v1::ResetRequest req;
    v1::SimReply reply;
    AIBO_RETURN_IF_ERROR(FromGrpcStatus(world_->Reset(&ctx, req, &reply), "Reset"));
  }
  if (s_.world.quiet_voice_id >= 0) {
    grpc::ClientContext ctx;
    v1::SayRequest req;
    req.set_voice_id(s_.world.quiet_voice_id);
    v1::SimReply reply;
    AIBO_RETURN_IF_ERROR(FromGrpcStatus(world_->Say(&ctx, req, &reply), "Say"));
  }
  if (ball != nullptr && ball->after_actions == 0) {
    AIBO_RETURN_IF_ERROR(PlaceBall(*ball));
  } else {
    AIBO_RETURN_IF_ERROR(PlaceBall(BallPlacement{}));
  }
  // The learner's state must be the world's as it is now: a few fresh frames.
  // In lockstep an action aibod sent just before the mode changed may be held
  // by the world, and the bridge sends no frame until it finishes: PumpStep
  // releases it (it belongs to no step the person judges; a stray episode is
  // ended below).
  auto fresh = [&]() -> Status {
    const uint64_t states = states_;
    AIBO_ASSIGN_OR_RETURN(const bool got, PumpStep([&] { return states_ >= states + 3; },
                                                   milliseconds(20000)));
    if (!got) {
      return DeadlineExceededError(
          "no sensor frames after resetting the world (logs in " + dir_ + ")");
    }
    return Status::Ok();
  };
  AIBO_RETURN_IF_ERROR(fresh());
  // When the robot ended an episode itself, it began the next one at once and
  // may have acted in it before the mode changed; that episode is not the
  // person's to judge, so it is ended with "episode done" (nothing learnt from
  // the ending, memory cleared) and a clean one begins.
  const uint64_t stray = last_episode_;
  if (steps_in_[stray] > 0) {
    AIBO_RETURN_IF_ERROR(SetMode("teach"));
    v1::TeleopRequest r;
    r.mutable_episode_done();
    SendTeleop(r);
    if (!Pump([&] { return ended_.count(stray) > 0; }, milliseconds(10000))) {
      return DeadlineExceededError("episode done did not end episode " +
                                   std::to_string(stray));
    }
    AIBO_RETURN_IF_ERROR(SetMode("idle"));
    AIBO_RETURN_IF_ERROR(fresh());
  }
  return Status::Ok();
}

}  // namespace aibo::teacher::detail
