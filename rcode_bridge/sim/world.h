// The simulated ERS-210 and its dog yard: a pure model, no I/O, no clock.
//
// The yard is the one of the thesis (section 5.2.2): three walls and one open
// side, so the robot can walk away, with a pink ball inside. Coordinates are
// millimetres in the floor plane: x runs along the open side from the left wall
// (x = 0) to the right wall (x = width), y runs from the open side (y = 0) to the
// back wall (y = depth). Angles are degrees, counter-clockwise positive, as in
// R-CODE (positive = left / up); heading 0 points along +x.
//
// Time is simulated and advances only through Advance() / RunUntilIdle(). The
// model takes its randomness from three streams seeded from WorldOptions::seed
// (action slip, sensor noise, the busy lab), so the same seed and the same calls
// give the same run, and reading a sensor more often does not change how the
// robot walks or when the lab gets busy.
//
// Thread-safety: not thread-safe. SimControl (sim_control.h) is the locked
// facade that servers and control services share.
#ifndef AIBO_RCODE_BRIDGE_SIM_WORLD_H_
#define AIBO_RCODE_BRIDGE_SIM_WORLD_H_

#include <cstdint>
#include <deque>
#include <optional>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "rcode_bridge/sim/detail/rng.h"

namespace aibo::sim {

// Simulated milliseconds since the world started.
using SimMillis = int64_t;

enum class Posture { kStanding, kSitting, kLying };
std::string_view PostureName(Posture posture);

struct Point {
  double x_mm = 0.0;
  double y_mm = 0.0;
};

// Robot body centre and heading.
struct Pose {
  double x_mm = 0.0;
  double y_mm = 0.0;
  double heading_deg = 0.0;
};

struct YardOptions {
  double width_mm = 1500.0;  // between the side walls
  double depth_mm = 1500.0;  // from the open side to the back wall
  double wall_height_mm = 300.0;
};

// Standard deviations of the simulated imperfections. All zero = exact.
struct NoiseOptions {
  double distance_sigma_mm = 10.0;    // IR reading
  double ball_distance_sigma = 0.04;  // Pink_Ball_D, fraction of the distance
  double ball_angle_sigma_deg = 1.0;  // Pink_Ball_H / Pink_Ball_V
  double walk_slip_sigma = 0.08;      // fraction of the distance walked
  double walk_drift_sigma_deg = 3.0;  // heading change over one walk
  double turn_sigma = 0.08;           // fraction of the angle turned
  double brightness_sigma = 4.0;

  // These levels times factor; factor 0 gives a noiseless world.
  NoiseOptions Scaled(double factor) const;
};

// People moving about the lab, as in the thesis's noisy environment.
struct BusyLabOptions {
  bool enabled = false;
  double ball_moves_per_minute = 0.5;    // someone puts the ball somewhere else
  double false_voices_per_minute = 1.0;  // speech misheard as a voice command
};

// The ERS-210's body, head, senses and speeds.
struct RobotOptions {
  Pose start_pose{750.0, 250.0, 90.0};  // near the open side, facing the back wall
  double body_radius_mm = 110.0;        // walls stop the body at this distance
  double head_offset_mm = 100.0;        // camera and IR sensor ahead of the centre
  double camera_height_standing_mm = 190.0;
  double camera_height_sitting_mm = 230.0;
  double camera_height_lying_mm = 110.0;
  double head_pan_min_deg = -82.0, head_pan_max_deg = 43.0;
  double head_tilt_min_deg = -90.0, head_tilt_max_deg = 90.0;
  double walk_speed_mm_per_s = 100.0;
  double turn_speed_deg_per_s = 45.0;
  double head_speed_deg_per_s = 200.0;
  double search_head_speed_deg_per_s = 120.0;
  SimMillis action_overhead_ms = 200;  // settling after each walk, turn, head move
  SimMillis posture_change_ms = 2000;
  SimMillis song_ms = 4000;
  double camera_half_fov_h_deg = 21.0;  // Pink_Ball_H spans about -20..21
  double camera_half_fov_v_deg = 26.0;  // Pink_Ball_V spans -26..26
  double ball_min_range_mm = 33.0;      // Pink_Ball_D spans 33..1094
  double ball_max_range_mm = 1094.0;
  double ir_min_mm = 100.0;  // Distance spans 100..900
  double ir_max_mm = 900.0;
  double max_walk_mm = 10000.0;  // longer WALK requests are refused
  double max_turn_deg = 3600.0;  // TURN requests beyond +-ten turns are refused
};

struct WorldOptions {
  uint64_t seed = 1;
  YardOptions yard;
  RobotOptions robot;
  // Where the ball starts; nullopt = no ball in the yard.
  std::optional<Point> ball = Point{1100.0, 1150.0};
  double ball_radius_mm = 40.0;
  NoiseOptions noise;
  BusyLabOptions busy_lab;
  // The clock behind Hour: time of day at simulated time 0, in seconds.
  int64_t clock_start_s = 14 * 3600;
  double brightness_day = 150.0;  // 07:00-19:00
  double brightness_night = 40.0;
  // Actions queued behind the running one; Enqueue refuses more (a client
  // cannot grow the queue without bound).
  size_t max_queued_actions = 64;
};

// A high-level R-CODE action (PLAY:ACTION:... or PLAY:MWCID:...).
struct Action {
  enum class Kind { kWalk, kTurn, kMoveHead, kSit, kStand, kLie, kSearchPinkBall, kSong };
  Kind kind = Kind::kStand;
  double a = 0.0;  // walk: direction; turn: angle; head: pan
  double b = 0.0;  // walk: distance mm; head: tilt
  int song_id = 0;

  static Action Walk(double direction_deg, double distance_mm) {
    return {Kind::kWalk, direction_deg, distance_mm};
  }
  static Action Turn(double angle_deg) { return {Kind::kTurn, angle_deg}; }
  static Action MoveHead(double pan_deg, double tilt_deg) {
    return {Kind::kMoveHead, pan_deg, tilt_deg};
  }
  static Action Sit() { return {Kind::kSit}; }
  static Action Stand() { return {Kind::kStand}; }
  static Action Lie() { return {Kind::kLie}; }
  static Action SearchPinkBall() { return {Kind::kSearchPinkBall}; }
  static Action Song(int id) { return {Kind::kSong, 0.0, 0.0, id}; }
};

// "walk", "turn", "move_head", "sit", "stand", "lie", "search_pink_ball", "song".
std::string_view ActionKindName(Action::Kind kind);

// The R-CODE variables the simulator serves (RCODE.md, Variables).
enum class Sensor {
  kDistance,
  kPinkBall,
  kPinkBallD,
  kPinkBallH,
  kPinkBallV,
  kHeadPan,
  kHeadTilt,
  kBrightness,
  kHour,
  kAuVoice,
  kAuVoiceId,
  kHeadPat,
  kHeadHit,
  kBackOn,
  kWait,
};

// The sensor with this R-CODE name (case-insensitive), e.g. "Pink_Ball_D".
std::optional<Sensor> SensorByName(std::string_view name);
std::string_view SensorName(Sensor sensor);

// Something a person does at a scheduled simulated time (scripted runs).
struct ScriptedEvent {
  enum class Kind { kSay, kPatHead, kHitHead, kPressBack, kPlaceBall, kRemoveBall };
  SimMillis at_ms = 0;
  Kind kind = Kind::kSay;
  int voice_id = 0;  // kSay
  Point ball;        // kPlaceBall
};

// What the camera would make of the ball now, without noise.
struct BallView {
  bool present = false;  // a ball is in the yard
  bool in_field_of_view = false;
  bool in_range = false;
  bool line_of_sight = false;
  bool visible = false;      // all of the above
  double distance_mm = 0.0;  // camera to ball centre
  double h_deg = 0.0;        // positive = left of the camera axis
  double v_deg = 0.0;        // positive = above the camera axis
};

// The truth behind the senses, for tests, scenarios and the teacher.
struct GroundTruth {
  SimMillis sim_time_ms = 0;
  Pose pose;
  double head_pan_deg = 0.0;
  double head_tilt_deg = 0.0;
  Posture posture = Posture::kStanding;
  int collisions = 0;    // walks stopped by a wall (or by the ball against one)
  bool in_yard = false;  // body centre between the walls and inside the open side
  bool ball_present = false;
  Point ball;
  bool ball_visible = false;
  int pending_actions = 0;                     // the Wait variable
  std::optional<Action::Kind> running_action;  // nullopt = idle
  int songs_started = 0;
  int last_song_id = -1;     // -1 = none yet
  bool action_held = false;  // set by SimControl: lockstep holds the pending actions
};

class World {
 public:
  explicit World(WorldOptions options = {});

  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // --- Actions ---

  // Queues an action behind the running one. Errors: INVALID_ARGUMENT for a
  // non-finite argument, a negative or too long walk, a turn beyond
  // max_turn_deg, or a negative song id, naming the value; RESOURCE_EXHAUSTED
  // when max_queued_actions are already queued.
  // Head targets outside the joint limits are clamped, as the robot does.
  Status Enqueue(const Action& action);
  // STOP_WALK: ends a running walk where the robot stands and drops queued
  // walks; other actions are untouched.
  void StopWalk();
  // STOP and the break commands: drops the queue and ends the running action
  // where it is.
  void ClearActions();
  // The Wait variable: queued plus unfinished actions.
  int pending_actions() const;

  // --- Time ---

  // Advances simulated time by dt_ms (>= 0; negative is ignored).
  void Advance(SimMillis dt_ms);
  // Advances until no action is pending; returns the simulated time that took.
  SimMillis RunUntilIdle();
  SimMillis now_ms() const { return now_; }

  // --- Senses ---

  // Reads an R-CODE variable as the robot reports it, noise included.
  // Latched flags report whether the event happened since they were cleared;
  // with auto_reset on, reading one clears it.
  int ReadSensor(Sensor sensor);
  // CLR:SENSORS: clears every latched flag.
  void ClearSensors();
  // SET:AutoReset:<0|1>.
  void set_auto_reset(bool on) { auto_reset_ = on; }
  bool auto_reset() const { return auto_reset_; }

  // Noise-free geometry behind Distance and the Pink_Ball variables.
  // Distance along the IR ray to a wall, the ball or the floor; infinity when
  // the ray meets nothing.
  double TrueDistanceMm() const;
  BallView ViewOfBall() const;

  // --- Control (a person in the lab; maps onto the SimWorld service) ---

  // A phrase was recognised: latches AU_Voice, sets AU_Voice_ID.
  // Errors: INVALID_ARGUMENT unless 0 <= voice_id <= 69.
  Status Say(int voice_id);
  void PatHead();    // latches Head_Pat
  void HitHead();    // latches Head_Hit
  void PressBack();  // latches Back_ON
  // Puts the ball at p (anywhere, also outside the yard). Errors:
  // INVALID_ARGUMENT for non-finite coordinates.
  Status PlaceBall(Point p);
  void RemoveBall();
  // Puts the robot at pose (default: the start pose), standing, head ahead;
  // empties the action queue, clears latched flags and the collision count.
  // Errors: INVALID_ARGUMENT for a non-finite pose.
  Status ResetRobot(std::optional<Pose> pose = std::nullopt);
  // ResetRobot() and the ball back where WorldOptions put it.
  void ResetYard();
  void SetNoise(const NoiseOptions& noise) { options_.noise = noise; }
  const NoiseOptions& noise() const { return options_.noise; }
  void SetBusyLab(const BusyLabOptions& busy_lab);
  // Schedules an event; events in the past happen at the next Advance.
  void Schedule(const ScriptedEvent& event);

  GroundTruth GetGroundTruth() const;
  const WorldOptions& options() const { return options_; }

 private:
  struct Running {
    Action action;
    SimMillis elapsed = 0;
    SimMillis duration = -1;  // -1: ends by itself (search)
    SimMillis prefix = 0;     // standing up before a walk or turn
    SimMillis move_ms = 0;    // walk / turn / head motion after the prefix
    double distance = 0.0;    // walk: planned distance with slip
    double direction = 0.0;   // walk: world direction
    double drift = 0.0;       // walk: heading change over the walk
    double turn = 0.0;        // turn: angle with noise
    double pan0 = 0.0, tilt0 = 0.0, pan1 = 0.0, tilt1 = 0.0;  // head motion
    int waypoint = 0;                                         // search
    bool blocked = false;                                     // walk hit a wall
  };

  void StartNext();
  void Step(SimMillis dt);
  void StepWalk(SimMillis t0, SimMillis t1);
  bool StepSearch(SimMillis dt);  // true when the search is over
  void FinishRunning();
  void MoveBody(double dx, double dy);
  void FireDueEvents();
  void Apply(const ScriptedEvent& event);
  void ScheduleBusyLab();
  void UpdateLatches();
  double CameraHeight() const;
  Point CameraPosition() const;
  double ClampPan(double pan) const;
  double ClampTilt(double tilt) const;
  bool InYard(Point p) const;

  WorldOptions options_;
  std::vector<std::pair<Point, Point>> walls_;
  detail::Rng action_rng_, sensor_rng_, busy_rng_;

  SimMillis now_ = 0;
  Pose pose_;
  double pan_ = 0.0, tilt_ = 0.0;
  Posture posture_ = Posture::kStanding;
  std::optional<Point> ball_;
  int collisions_ = 0;
  int songs_started_ = 0;
  int last_song_id_ = -1;

  std::optional<Running> running_;
  std::deque<Action> queue_;
  std::vector<ScriptedEvent> scripted_;  // sorted by at_ms
  SimMillis next_ball_move_ms_ = -1;     // busy lab; -1 = off
  SimMillis next_false_voice_ms_ = -1;

  bool auto_reset_ = false;
  bool pink_ball_latch_ = false;
  bool au_voice_latch_ = false;
  int au_voice_id_ = 0;
  bool head_pat_latch_ = false;
  bool head_hit_latch_ = false;
  bool back_on_latch_ = false;
};

}  // namespace aibo::sim

#endif  // AIBO_RCODE_BRIDGE_SIM_WORLD_H_
