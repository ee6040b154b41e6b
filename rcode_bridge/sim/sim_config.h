// Configuration of an aibo-sim run: the TOML file and the command-line value
// parsers, gathered into one SimConfig that main() hands to the world, the
// clock and the server. Flags given on the command line override the file.
//
// File format (every key optional):
//   seed = 7
//   speed = 4.0            # or "max"
//   [server]   port = 21002   bind = "127.0.0.1"
//   [limits]   max_variables = 1000   max_queued_actions = 64
//              reply_buffer_kib = 256   idle_timeout_s = 60   # 0 = never
//   [yard]     width_mm = 1500.0   depth_mm = 1500.0   wall_height_mm = 300.0
//   [ball]     present = true   x_mm = 1100.0   y_mm = 1150.0
//   [robot]    x_mm = 750.0   y_mm = 250.0   heading_deg = 90.0
//   [noise]    scale = 1.0   # 0 = exact sensors and moves
//   [busy_lab] enabled = true   ball_moves_per_minute = 0.5   false_voices_per_minute
//   = 1.0 [clock]    start_hour = 14
//   [[event]]  at_s = 5.0   say = 37          # or touch = "head_pat" | "head_hit" |
//   "back",
//                                             # ball = [x, y], remove_ball = true
//
// Thread-safety: pure functions over caller-owned values.
#ifndef AIBO_RCODE_BRIDGE_SIM_SIM_CONFIG_H_
#define AIBO_RCODE_BRIDGE_SIM_SIM_CONFIG_H_

#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "rcode_bridge/sim/rcode_server.h"
#include "rcode_bridge/sim/world.h"

namespace aibo::sim {

struct SimConfig {
  WorldOptions world;
  double speed = 1.0;  // simulated seconds per real second; 0 = max
  double noise_scale = 1.0;
  RcodeServerOptions server;
  std::vector<ScriptedEvent> script;
};

// "max" (0), or a positive number. Errors: INVALID_ARGUMENT otherwise.
StatusOr<double> ParseSpeed(std::string_view text);

// "x,y" in millimetres. Errors: INVALID_ARGUMENT.
StatusOr<Point> ParsePoint(std::string_view text);

// A scripted event from a flag value: "T:ID" for kSay, "T" for the touches and
// kRemoveBall, "T:X,Y" for kPlaceBall; T in simulated seconds.
// Errors: INVALID_ARGUMENT.
StatusOr<ScriptedEvent> ParseScriptedEvent(ScriptedEvent::Kind kind,
                                           std::string_view text);

// Overwrites the fields of *config that the TOML file sets.
// Errors: NOT_FOUND when the file cannot be read, INVALID_ARGUMENT for a
// syntax error or a value of the wrong type or range.
Status LoadTomlConfig(const std::string& path, SimConfig* config);

}  // namespace aibo::sim

#endif  // AIBO_RCODE_BRIDGE_SIM_SIM_CONFIG_H_
