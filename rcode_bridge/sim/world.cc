#include "rcode_bridge/sim/world.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>

namespace aibo::sim {

namespace {

// Motion is integrated in ticks this long, and walks in steps this short, so a
// body never tunnels through a wall and a sweeping head never skips the ball.
constexpr SimMillis kTickMs = 10;
constexpr double kMaxStepMm = 5.0;
constexpr double kEps = 1e-9;
constexpr int kMaxVoiceId = 69;
constexpr SimMillis kSamePostureMs = 200;
constexpr SimMillis kHeadSettleMs = 50;
constexpr SimMillis kMsPerHour = 3600 * 1000;

constexpr double Rad(double deg) { return deg * std::numbers::pi / 180.0; }
constexpr double Deg(double rad) { return rad * 180.0 / std::numbers::pi; }

// Wraps to (-180, 180].
double NormalizeDeg(double deg) {
  deg = std::fmod(deg, 360.0);
  if (deg > 180.0) deg -= 360.0;
  if (deg <= -180.0) deg += 360.0;
  return deg;
}

// A number for an error message: "5000", "-12.5", "9e+18".
std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

double DistanceToSegment(Point p, Point a, Point b) {
  const double vx = b.x_mm - a.x_mm, vy = b.y_mm - a.y_mm;
  const double len2 = vx * vx + vy * vy;
  double t = len2 > 0 ? ((p.x_mm - a.x_mm) * vx + (p.y_mm - a.y_mm) * vy) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p.x_mm - (a.x_mm + t * vx), p.y_mm - (a.y_mm + t * vy));
}

// Distance along the ray (origin o, unit direction d) to segment ab, if hit.
std::optional<double> RayHitsSegment(Point o, double dx, double dy, Point a, Point b) {
  const double ex = b.x_mm - a.x_mm, ey = b.y_mm - a.y_mm;
  const double denom = dx * ey - dy * ex;
  if (std::abs(denom) < kEps) return std::nullopt;
  const double wx = a.x_mm - o.x_mm, wy = a.y_mm - o.y_mm;
  const double s = (wx * ey - wy * ex) / denom;  // along the ray
  const double u = (wx * dy - wy * dx) / denom;  // along the segment
  if (s < 0 || u < 0 || u > 1) return std::nullopt;
  return s;
}

bool SegmentsCross(Point p, Point q, Point a, Point b) {
  const double len = std::hypot(q.x_mm - p.x_mm, q.y_mm - p.y_mm);
  if (len < kEps) return false;
  const auto s =
      RayHitsSegment(p, (q.x_mm - p.x_mm) / len, (q.y_mm - p.y_mm) / len, a, b);
  return s.has_value() && *s <= len;
}

bool Finite(double v) { return std::isfinite(v); }

std::string Upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

constexpr std::array<std::pair<Sensor, std::string_view>, 15> kSensorNames = {{
    {Sensor::kDistance, "Distance"},
    {Sensor::kPinkBall, "Pink_Ball"},
    {Sensor::kPinkBallD, "Pink_Ball_D"},
    {Sensor::kPinkBallH, "Pink_Ball_H"},
    {Sensor::kPinkBallV, "Pink_Ball_V"},
    {Sensor::kHeadPan, "Head_Pan"},
    {Sensor::kHeadTilt, "Head_Tilt"},
    {Sensor::kBrightness, "Brightness"},
    {Sensor::kHour, "Hour"},
    {Sensor::kAuVoice, "AU_Voice"},
    {Sensor::kAuVoiceId, "AU_Voice_ID"},
    {Sensor::kHeadPat, "Head_Pat"},
    {Sensor::kHeadHit, "Head_Hit"},
    {Sensor::kBackOn, "Back_ON"},
    {Sensor::kWait, "Wait"},
}};

}  // namespace

std::string_view ActionKindName(Action::Kind kind) {
  switch (kind) {
    case Action::Kind::kWalk:
      return "walk";
    case Action::Kind::kTurn:
      return "turn";
    case Action::Kind::kMoveHead:
      return "move_head";
    case Action::Kind::kSit:
      return "sit";
    case Action::Kind::kStand:
      return "stand";
    case Action::Kind::kLie:
      return "lie";
    case Action::Kind::kSearchPinkBall:
      return "search_pink_ball";
    case Action::Kind::kSong:
      return "song";
  }
  return "unknown";
}

std::string_view PostureName(Posture posture) {
  switch (posture) {
    case Posture::kStanding:
      return "standing";
    case Posture::kSitting:
      return "sitting";
    case Posture::kLying:
      return "lying";
  }
  return "unknown";
}

std::optional<Sensor> SensorByName(std::string_view name) {
  const std::string upper = Upper(name);
  for (const auto& [sensor, sensor_name] : kSensorNames) {
    if (Upper(sensor_name) == upper) return sensor;
  }
  return std::nullopt;
}

std::string_view SensorName(Sensor sensor) {
  for (const auto& [s, name] : kSensorNames) {
    if (s == sensor) return name;
  }
  return "?";
}

NoiseOptions NoiseOptions::Scaled(double factor) const {
  NoiseOptions n = *this;
  n.distance_sigma_mm *= factor;
  n.ball_distance_sigma *= factor;
  n.ball_angle_sigma_deg *= factor;
  n.walk_slip_sigma *= factor;
  n.walk_drift_sigma_deg *= factor;
  n.turn_sigma *= factor;
  n.brightness_sigma *= factor;
  return n;
}

World::World(WorldOptions options)
    : options_(std::move(options)),
      action_rng_(options_.seed * 3 + 1),
      sensor_rng_(options_.seed * 3 + 2),
      busy_rng_(options_.seed * 3 + 3) {
  const double w = options_.yard.width_mm, d = options_.yard.depth_mm;
  walls_ = {
      {Point{0, 0}, Point{0, d}}, {Point{0, d}, Point{w, d}}, {Point{w, d}, Point{w, 0}}};
  ball_ = options_.ball;
  pose_ = options_.robot.start_pose;
  ScheduleBusyLab();
  UpdateLatches();
}

// --- Actions ---

Status World::Enqueue(const Action& action) {
  if (!Finite(action.a) || !Finite(action.b)) {
    return InvalidArgumentError("action argument is not a finite number");
  }
  const RobotOptions& r = options_.robot;
  if (action.kind == Action::Kind::kWalk && (action.b < 0 || action.b > r.max_walk_mm)) {
    return InvalidArgumentError("walk distance " + Num(action.b) + " mm is outside 0.." +
                                Num(r.max_walk_mm) + " mm");
  }
  // Also keeps the turn's duration far inside SimMillis.
  if (action.kind == Action::Kind::kTurn && std::abs(action.a) > r.max_turn_deg) {
    return InvalidArgumentError("turn angle " + Num(action.a) + " deg is outside -" +
                                Num(r.max_turn_deg) + ".." + Num(r.max_turn_deg) +
                                " deg");
  }
  if (action.kind == Action::Kind::kSong && action.song_id < 0) {
    return InvalidArgumentError("song id must not be negative");
  }
  if (queue_.size() >= options_.max_queued_actions) {
    return ResourceExhaustedError("action queue is full (" +
                                  std::to_string(options_.max_queued_actions) +
                                  " actions)");
  }
  queue_.push_back(action);
  if (!running_) StartNext();
  return Status::Ok();
}

void World::StopWalk() {
  std::erase_if(queue_, [](const Action& a) { return a.kind == Action::Kind::kWalk; });
  if (running_ && running_->action.kind == Action::Kind::kWalk) {
    FinishRunning();
    StartNext();
  }
}

void World::ClearActions() {
  queue_.clear();
  if (running_) FinishRunning();
}

int World::pending_actions() const {
  return static_cast<int>(queue_.size()) + (running_ ? 1 : 0);
}

void World::StartNext() {
  if (running_ || queue_.empty()) return;
  const Action action = queue_.front();
  queue_.pop_front();
  const RobotOptions& r = options_.robot;
  const NoiseOptions& n = options_.noise;
  Running run;
  run.action = action;
  const bool needs_standing =
      action.kind == Action::Kind::kWalk || action.kind == Action::Kind::kTurn;
  // The robot stands up by itself before it walks or turns.
  if (needs_standing && posture_ != Posture::kStanding) run.prefix = r.posture_change_ms;
  switch (action.kind) {
    case Action::Kind::kWalk: {
      run.move_ms =
          static_cast<SimMillis>(std::llround(action.b / r.walk_speed_mm_per_s * 1000));
      run.distance =
          std::max(0.0, action.b * (1.0 + n.walk_slip_sigma * action_rng_.Gaussian()));
      run.direction = action.a;
      run.drift = n.walk_drift_sigma_deg * action_rng_.Gaussian();
      run.duration = run.prefix + run.move_ms + r.action_overhead_ms;
      break;
    }
    case Action::Kind::kTurn: {
      run.move_ms = static_cast<SimMillis>(
          std::llround(std::abs(action.a) / r.turn_speed_deg_per_s * 1000));
      run.turn = action.a * (1.0 + n.turn_sigma * action_rng_.Gaussian());
      run.duration = run.prefix + run.move_ms + r.action_overhead_ms;
      break;
    }
    case Action::Kind::kMoveHead: {
      run.pan0 = pan_;
      run.tilt0 = tilt_;
      run.pan1 = ClampPan(action.a);
      run.tilt1 = ClampTilt(action.b);
      const double sweep =
          std::max(std::abs(run.pan1 - pan_), std::abs(run.tilt1 - tilt_));
      run.move_ms =
          static_cast<SimMillis>(std::llround(sweep / r.head_speed_deg_per_s * 1000));
      run.duration = run.move_ms + kHeadSettleMs;
      break;
    }
    case Action::Kind::kSit:
    case Action::Kind::kStand:
    case Action::Kind::kLie: {
      const Posture target = action.kind == Action::Kind::kSit   ? Posture::kSitting
                             : action.kind == Action::Kind::kLie ? Posture::kLying
                                                                 : Posture::kStanding;
      run.duration = target == posture_ ? kSamePostureMs : r.posture_change_ms;
      break;
    }
    case Action::Kind::kSearchPinkBall:
      run.duration = -1;
      break;
    case Action::Kind::kSong:
      ++songs_started_;
      last_song_id_ = action.song_id;
      run.duration = r.song_ms;
      break;
  }
  // Every timed action takes at least a millisecond, so time always moves on.
  if (run.duration >= 0) run.duration = std::max<SimMillis>(run.duration, 1);
  running_ = run;
}

void World::FinishRunning() {
  if (!running_) return;
  const Running& run = *running_;
  const bool completed = run.duration >= 0 && run.elapsed >= run.duration;
  switch (run.action.kind) {
    case Action::Kind::kSit:
      if (completed) posture_ = Posture::kSitting;
      break;
    case Action::Kind::kStand:
      if (completed) posture_ = Posture::kStanding;
      break;
    case Action::Kind::kLie:
      if (completed) posture_ = Posture::kLying;
      break;
    default:
      break;
  }
  running_.reset();
}

// --- Time ---

void World::Advance(SimMillis dt_ms) {
  if (dt_ms <= 0) {
    FireDueEvents();
    return;
  }
  const SimMillis end = now_ + dt_ms;
  while (now_ < end) {
    SimMillis next = end;
    if (!scripted_.empty())
      next = std::min(next, std::max(now_, scripted_.front().at_ms));
    if (next_ball_move_ms_ >= 0) next = std::min(next, next_ball_move_ms_);
    if (next_false_voice_ms_ >= 0) next = std::min(next, next_false_voice_ms_);
    if (running_) {
      next = std::min(next, now_ + kTickMs);
      if (running_->duration >= 0) {
        next = std::min(next, now_ + (running_->duration - running_->elapsed));
      }
    }
    next = std::max(next, now_);
    if (running_ && next > now_) Step(next - now_);
    now_ = next;
    FireDueEvents();
    if (!running_) StartNext();
    UpdateLatches();
  }
}

SimMillis World::RunUntilIdle() {
  const SimMillis start = now_;
  while (running_) {
    const SimMillis left =
        running_->duration >= 0 ? running_->duration - running_->elapsed : kTickMs;
    Advance(std::max<SimMillis>(left, 1));
  }
  return now_ - start;
}

void World::Step(SimMillis dt) {
  Running& run = *running_;
  const SimMillis t0 = run.elapsed, t1 = run.elapsed + dt;
  run.elapsed = t1;
  if (run.prefix > 0 && t0 < run.prefix && t1 >= run.prefix)
    posture_ = Posture::kStanding;
  switch (run.action.kind) {
    case Action::Kind::kWalk:
      StepWalk(t0, t1);
      break;
    case Action::Kind::kTurn: {
      if (run.move_ms <= 0) break;
      const double a = std::clamp<double>(t0 - run.prefix, 0, run.move_ms);
      const double b = std::clamp<double>(t1 - run.prefix, 0, run.move_ms);
      pose_.heading_deg =
          NormalizeDeg(pose_.heading_deg + run.turn * (b - a) / run.move_ms);
      break;
    }
    case Action::Kind::kMoveHead: {
      const double f =
          run.move_ms > 0 ? std::min(1.0, static_cast<double>(t1) / run.move_ms) : 1.0;
      pan_ = run.pan0 + (run.pan1 - run.pan0) * f;
      tilt_ = run.tilt0 + (run.tilt1 - run.tilt0) * f;
      break;
    }
    case Action::Kind::kSearchPinkBall:
      if (StepSearch(dt)) {
        FinishRunning();
        return;
      }
      break;
    default:
      break;
  }
  if (run.duration >= 0 && run.elapsed >= run.duration) FinishRunning();
}

void World::StepWalk(SimMillis t0, SimMillis t1) {
  Running& run = *running_;
  if (run.move_ms <= 0) return;
  const double a = std::clamp<double>(t0 - run.prefix, 0, run.move_ms);
  const double b = std::clamp<double>(t1 - run.prefix, 0, run.move_ms);
  if (b <= a) return;
  const double frac = (b - a) / run.move_ms;
  pose_.heading_deg = NormalizeDeg(pose_.heading_deg + run.drift * frac);
  if (run.blocked) return;  // pushing against the wall for the rest of the walk
  double left = run.distance * frac;
  const double dir = Rad(pose_.heading_deg + run.direction);
  const double ux = std::cos(dir), uy = std::sin(dir);
  while (left > kEps && !run.blocked) {
    const double step = std::min(left, kMaxStepMm);
    MoveBody(ux * step, uy * step);
    left -= step;
  }
}

void World::MoveBody(double dx, double dy) {
  const double radius = options_.robot.body_radius_mm;
  const Point from{pose_.x_mm, pose_.y_mm};
  const Point to{from.x_mm + dx, from.y_mm + dy};
  auto block = [this] {
    running_->blocked = true;
    ++collisions_;
  };
  // Blocked when the step sinks the body further into a wall; stepping away
  // from a wall it already touches is allowed.
  for (const auto& [a, b] : walls_) {
    const double d_to = DistanceToSegment(to, a, b);
    if (d_to < radius && d_to < DistanceToSegment(from, a, b) - kEps) return block();
  }
  if (ball_) {
    const double reach = radius + options_.ball_radius_mm;
    double bx = ball_->x_mm - to.x_mm, by = ball_->y_mm - to.y_mm;
    const double d = std::hypot(bx, by);
    if (d < reach) {
      // The body pushes the ball ahead of it; a wall stops the ball.
      if (d < kEps) {
        bx = dx;
        by = dy;
      }
      const double len = std::hypot(bx, by);
      Point pushed{to.x_mm + bx / len * reach, to.y_mm + by / len * reach};
      const double r = options_.ball_radius_mm;
      const double w = options_.yard.width_mm, depth = options_.yard.depth_mm;
      if (pushed.y_mm <= depth && InYard(*ball_)) {
        pushed.x_mm = std::clamp(pushed.x_mm, r, w - r);
        pushed.y_mm = std::min(pushed.y_mm, depth - r);
      }
      if (std::hypot(pushed.x_mm - to.x_mm, pushed.y_mm - to.y_mm) < reach - 1e-6) {
        return block();
      }
      ball_ = pushed;
    }
  }
  pose_.x_mm = to.x_mm;
  pose_.y_mm = to.y_mm;
}

bool World::StepSearch(SimMillis dt) {
  Running& run = *running_;
  const RobotOptions& r = options_.robot;
  // Sweep the horizon from left to right, then a lower band back, then look
  // ahead again: the ball lies on the floor, so lower bands see it close by.
  const std::array<std::pair<double, double>, 5> waypoints = {{
      {r.head_pan_max_deg, 0.0},
      {r.head_pan_min_deg, 0.0},
      {r.head_pan_min_deg, -35.0},
      {r.head_pan_max_deg, -35.0},
      {0.0, 0.0},
  }};
  if (ViewOfBall().visible) return true;
  double budget = r.search_head_speed_deg_per_s * static_cast<double>(dt) / 1000.0;
  while (budget > kEps && run.waypoint < static_cast<int>(waypoints.size())) {
    const auto [tp, tt] = waypoints[run.waypoint];
    const double dp = ClampPan(tp) - pan_, dtl = ClampTilt(tt) - tilt_;
    const double dist = std::max(std::abs(dp), std::abs(dtl));
    if (dist <= budget) {
      pan_ += dp;
      tilt_ += dtl;
      budget -= dist;
      ++run.waypoint;
    } else {
      pan_ += dp * budget / dist;
      tilt_ += dtl * budget / dist;
      budget = 0;
    }
  }
  if (ViewOfBall().visible) return true;
  return run.waypoint >= static_cast<int>(waypoints.size());  // gave up
}

// --- Events ---

void World::FireDueEvents() {
  while (!scripted_.empty() && scripted_.front().at_ms <= now_) {
    const ScriptedEvent e = scripted_.front();
    scripted_.erase(scripted_.begin());
    Apply(e);
  }
  const double w = options_.yard.width_mm, d = options_.yard.depth_mm;
  while (next_ball_move_ms_ >= 0 && next_ball_move_ms_ <= now_) {
    if (ball_) {
      // Someone puts the ball somewhere else in the yard, clear of the walls.
      const double m = std::min({150.0, w / 4, d / 4});
      ball_ = Point{busy_rng_.Uniform(m, w - m), busy_rng_.Uniform(m, d - m)};
    }
    next_ball_move_ms_ += 1 + static_cast<SimMillis>(busy_rng_.Exponential(
                                  60000.0 / options_.busy_lab.ball_moves_per_minute));
  }
  while (next_false_voice_ms_ >= 0 && next_false_voice_ms_ <= now_) {
    au_voice_latch_ = true;
    au_voice_id_ = static_cast<int>(busy_rng_.Below(kMaxVoiceId + 1));
    next_false_voice_ms_ += 1 + static_cast<SimMillis>(busy_rng_.Exponential(
                                    60000.0 / options_.busy_lab.false_voices_per_minute));
  }
}

void World::Apply(const ScriptedEvent& event) {
  switch (event.kind) {
    case ScriptedEvent::Kind::kSay:
      (void)Say(event.voice_id);
      break;
    case ScriptedEvent::Kind::kPatHead:
      PatHead();
      break;
    case ScriptedEvent::Kind::kHitHead:
      HitHead();
      break;
    case ScriptedEvent::Kind::kPressBack:
      PressBack();
      break;
    case ScriptedEvent::Kind::kPlaceBall:
      (void)PlaceBall(event.ball);
      break;
    case ScriptedEvent::Kind::kRemoveBall:
      RemoveBall();
      break;
  }
}

void World::Schedule(const ScriptedEvent& event) {
  const auto at =
      std::upper_bound(scripted_.begin(), scripted_.end(), event.at_ms,
                       [](SimMillis t, const ScriptedEvent& e) { return t < e.at_ms; });
  scripted_.insert(at, event);
}

void World::SetBusyLab(const BusyLabOptions& busy_lab) {
  options_.busy_lab = busy_lab;
  ScheduleBusyLab();
}

void World::ScheduleBusyLab() {
  const BusyLabOptions& b = options_.busy_lab;
  next_ball_move_ms_ = -1;
  next_false_voice_ms_ = -1;
  if (!b.enabled) return;
  if (b.ball_moves_per_minute > 0) {
    next_ball_move_ms_ =
        now_ + 1 +
        static_cast<SimMillis>(busy_rng_.Exponential(60000.0 / b.ball_moves_per_minute));
  }
  if (b.false_voices_per_minute > 0) {
    next_false_voice_ms_ = now_ + 1 +
                           static_cast<SimMillis>(busy_rng_.Exponential(
                               60000.0 / b.false_voices_per_minute));
  }
}

void World::UpdateLatches() {
  if (ViewOfBall().visible) pink_ball_latch_ = true;
}

// --- Senses ---

int World::ReadSensor(Sensor sensor) {
  const RobotOptions& r = options_.robot;
  const NoiseOptions& n = options_.noise;
  auto latched = [this](bool& flag) {
    const bool v = flag;
    if (auto_reset_) flag = false;
    return v ? 1 : 0;
  };
  switch (sensor) {
    case Sensor::kDistance: {
      double d = TrueDistanceMm();
      if (std::isfinite(d)) d += n.distance_sigma_mm * sensor_rng_.Gaussian();
      return static_cast<int>(std::lround(std::clamp(d, r.ir_min_mm, r.ir_max_mm)));
    }
    case Sensor::kPinkBall: {
      const bool now_visible = ViewOfBall().visible;
      const int v = latched(pink_ball_latch_);
      return (v || now_visible) ? 1 : 0;
    }
    case Sensor::kPinkBallD: {
      const BallView view = ViewOfBall();
      if (!view.visible) return 0;
      const double d =
          view.distance_mm * (1.0 + n.ball_distance_sigma * sensor_rng_.Gaussian());
      return static_cast<int>(
          std::lround(std::clamp(d, r.ball_min_range_mm, r.ball_max_range_mm)));
    }
    case Sensor::kPinkBallH: {
      const BallView view = ViewOfBall();
      if (!view.visible) return 0;
      const double h = view.h_deg + n.ball_angle_sigma_deg * sensor_rng_.Gaussian();
      return static_cast<int>(
          std::lround(std::clamp(h, -r.camera_half_fov_h_deg, r.camera_half_fov_h_deg)));
    }
    case Sensor::kPinkBallV: {
      const BallView view = ViewOfBall();
      if (!view.visible) return 0;
      const double v = view.v_deg + n.ball_angle_sigma_deg * sensor_rng_.Gaussian();
      return static_cast<int>(
          std::lround(std::clamp(v, -r.camera_half_fov_v_deg, r.camera_half_fov_v_deg)));
    }
    case Sensor::kHeadPan:
      return static_cast<int>(std::lround(pan_));
    case Sensor::kHeadTilt:
      return static_cast<int>(std::lround(tilt_));
    case Sensor::kBrightness: {
      const int hour = ReadSensor(Sensor::kHour);
      const double base =
          (hour >= 7 && hour < 19) ? options_.brightness_day : options_.brightness_night;
      const double b = base + n.brightness_sigma * sensor_rng_.Gaussian();
      return static_cast<int>(std::lround(std::clamp(b, 0.0, 255.0)));
    }
    case Sensor::kHour: {
      const SimMillis ms = options_.clock_start_s * 1000 + now_;
      return static_cast<int>((ms / kMsPerHour) % 24);
    }
    case Sensor::kAuVoice:
      return latched(au_voice_latch_);
    case Sensor::kAuVoiceId:
      return au_voice_id_;
    case Sensor::kHeadPat:
      return latched(head_pat_latch_);
    case Sensor::kHeadHit:
      return latched(head_hit_latch_);
    case Sensor::kBackOn:
      return latched(back_on_latch_);
    case Sensor::kWait:
      return pending_actions();
  }
  return 0;
}

void World::ClearSensors() {
  pink_ball_latch_ = au_voice_latch_ = head_pat_latch_ = head_hit_latch_ =
      back_on_latch_ = false;
}

double World::CameraHeight() const {
  const RobotOptions& r = options_.robot;
  switch (posture_) {
    case Posture::kStanding:
      return r.camera_height_standing_mm;
    case Posture::kSitting:
      return r.camera_height_sitting_mm;
    case Posture::kLying:
      return r.camera_height_lying_mm;
  }
  return r.camera_height_standing_mm;
}

Point World::CameraPosition() const {
  const double h = Rad(pose_.heading_deg);
  const double off = options_.robot.head_offset_mm;
  return Point{pose_.x_mm + off * std::cos(h), pose_.y_mm + off * std::sin(h)};
}

double World::TrueDistanceMm() const {
  const Point c = CameraPosition();
  const double z = CameraHeight();
  const double az = Rad(pose_.heading_deg + pan_), el = Rad(tilt_);
  const double dx = std::cos(az), dy = std::sin(az);
  const double ce = std::cos(el), se = std::sin(el);
  double best = std::numeric_limits<double>::infinity();
  if (se < -kEps) best = z / -se;  // the floor
  if (ce > kEps) {
    for (const auto& [a, b] : walls_) {
      const auto s2 = RayHitsSegment(c, dx, dy, a, b);
      if (!s2) continue;
      const double s = *s2 / ce;
      const double hz = z + s * se;
      if (hz >= 0 && hz <= options_.yard.wall_height_mm) best = std::min(best, s);
    }
  }
  if (ball_) {
    // Ray against the ball, a sphere resting on the floor.
    const double r = options_.ball_radius_mm;
    const double ox = c.x_mm - ball_->x_mm, oy = c.y_mm - ball_->y_mm, oz = z - r;
    const double ux = dx * ce, uy = dy * ce, uz = se;
    const double bq = ox * ux + oy * uy + oz * uz;
    const double cq = ox * ox + oy * oy + oz * oz - r * r;
    const double disc = bq * bq - cq;
    if (disc >= 0) {
      const double s = -bq - std::sqrt(disc);
      if (s >= 0) best = std::min(best, s);
    }
  }
  return best;
}

BallView World::ViewOfBall() const {
  BallView view;
  if (!ball_) return view;
  view.present = true;
  const RobotOptions& r = options_.robot;
  const Point c = CameraPosition();
  const double gx = ball_->x_mm - c.x_mm, gy = ball_->y_mm - c.y_mm;
  const double ground = std::hypot(gx, gy);
  const double dz = options_.ball_radius_mm - CameraHeight();
  view.distance_mm = std::hypot(ground, dz);
  view.h_deg = NormalizeDeg(Deg(std::atan2(gy, gx)) - pose_.heading_deg - pan_);
  view.v_deg = Deg(std::atan2(dz, ground)) - tilt_;
  view.in_field_of_view = std::abs(view.h_deg) <= r.camera_half_fov_h_deg + kEps &&
                          std::abs(view.v_deg) <= r.camera_half_fov_v_deg + kEps;
  view.in_range =
      view.distance_mm >= r.ball_min_range_mm && view.distance_mm <= r.ball_max_range_mm;
  view.line_of_sight = true;
  for (const auto& [a, b] : walls_) {
    if (SegmentsCross(c, *ball_, a, b)) {
      view.line_of_sight = false;
      break;
    }
  }
  view.visible = view.in_field_of_view && view.in_range && view.line_of_sight;
  return view;
}

// --- Control ---

Status World::Say(int voice_id) {
  if (voice_id < 0 || voice_id > kMaxVoiceId) {
    return InvalidArgumentError("voice id must be 0.." + std::to_string(kMaxVoiceId) +
                                ", got " + std::to_string(voice_id));
  }
  au_voice_latch_ = true;
  au_voice_id_ = voice_id;
  return Status::Ok();
}

void World::PatHead() { head_pat_latch_ = true; }
void World::HitHead() { head_hit_latch_ = true; }
void World::PressBack() { back_on_latch_ = true; }

Status World::PlaceBall(Point p) {
  if (!Finite(p.x_mm) || !Finite(p.y_mm)) {
    return InvalidArgumentError("ball position is not finite");
  }
  ball_ = p;
  UpdateLatches();
  return Status::Ok();
}

void World::RemoveBall() { ball_.reset(); }

Status World::ResetRobot(std::optional<Pose> pose) {
  const Pose p = pose.value_or(options_.robot.start_pose);
  if (!Finite(p.x_mm) || !Finite(p.y_mm) || !Finite(p.heading_deg)) {
    return InvalidArgumentError("robot pose is not finite");
  }
  queue_.clear();
  running_.reset();
  pose_ = p;
  pose_.heading_deg = NormalizeDeg(p.heading_deg);
  pan_ = tilt_ = 0.0;
  posture_ = Posture::kStanding;
  collisions_ = 0;
  ClearSensors();
  UpdateLatches();
  return Status::Ok();
}

void World::ResetYard() {
  ball_ = options_.ball;
  (void)ResetRobot();
}

GroundTruth World::GetGroundTruth() const {
  GroundTruth g;
  g.sim_time_ms = now_;
  g.pose = pose_;
  g.head_pan_deg = pan_;
  g.head_tilt_deg = tilt_;
  g.posture = posture_;
  g.collisions = collisions_;
  g.in_yard = InYard(Point{pose_.x_mm, pose_.y_mm});
  g.ball_present = ball_.has_value();
  if (ball_) g.ball = *ball_;
  g.ball_visible = ViewOfBall().visible;
  g.pending_actions = pending_actions();
  if (running_) g.running_action = running_->action.kind;
  g.songs_started = songs_started_;
  g.last_song_id = last_song_id_;
  return g;
}

double World::ClampPan(double pan) const {
  return std::clamp(pan, options_.robot.head_pan_min_deg,
                    options_.robot.head_pan_max_deg);
}

double World::ClampTilt(double tilt) const {
  return std::clamp(tilt, options_.robot.head_tilt_min_deg,
                    options_.robot.head_tilt_max_deg);
}

bool World::InYard(Point p) const {
  return p.x_mm >= 0 && p.x_mm <= options_.yard.width_mm && p.y_mm >= 0 &&
         p.y_mm <= options_.yard.depth_mm;
}

}  // namespace aibo::sim
