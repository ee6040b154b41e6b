// The joystick and keyboard mapping of aibo-joy: which stick direction, button
// or key makes which teleop intent (an action, praise, scold, episode done,
// stop), plus the dead-man, deadzone and autorepeat settings. Read from a TOML
// file (deploy/joy-default.toml documents every field); fields the file leaves
// out keep DefaultJoyMapping()'s values. No SDL here: controls are named and
// numbered as SDL's GameController API names and numbers them.
//
// A JoyMapping is a plain value; safe to share once built.
#ifndef AIBO_CLIENTS_JOY_JOY_MAPPING_H_
#define AIBO_CLIENTS_JOY_JOY_MAPPING_H_

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/status.h"

namespace aibo::joy {

enum class IntentKind { kAction, kPraise, kScold, kEpisodeDone, kStop, kQuit };

// What a person asked for with one control.
struct Intent {
  IntentKind kind = IntentKind::kStop;
  int action = -1;     // kAction only: the action id, 0..23
  std::string source;  // the control that made it, e.g. "left stick up", "key w"

  friend bool operator==(const Intent& a, const Intent& b) {
    return a.kind == b.kind && a.action == b.action;
  }
};

// "walk_forward", "praise", "scold", "episode_done", "stop", "quit".
std::string IntentName(const Intent& intent);
// Accepts an action's snake_case name or praise|scold|episode_done|stop|quit.
// INVALID_ARGUMENT naming the word and the accepted ones otherwise.
StatusOr<Intent> IntentFromName(std::string_view name);

// SDL_GameControllerButton's numbering and SDL's names for them.
inline constexpr int kNumButtons = 21;
// SDL_GameControllerAxis's numbering: leftx lefty rightx righty lefttrigger
// righttrigger. Stick axes read -1..1 (y positive downwards, as SDL has it);
// triggers 0..1.
inline constexpr int kNumAxes = 6;
inline constexpr int kAxisLeftX = 0, kAxisLeftY = 1, kAxisRightX = 2, kAxisRightY = 3,
                     kAxisLeftTrigger = 4, kAxisRightTrigger = 5;
inline constexpr int kButtonLeftShoulder = 9;

std::string_view ButtonName(int button);  // "a" ... "touchpad"; "" out of range
std::string_view AxisName(int axis);      // "leftx" ... "righttrigger"

// Something that can be pressed: a button, or a trigger pulled past the
// mapping's trigger_threshold.
struct Control {
  bool trigger = false;
  int index = 0;  // a button number, or kAxisLeftTrigger / kAxisRightTrigger

  friend bool operator==(const Control& a, const Control& b) {
    return a.trigger == b.trigger && a.index == b.index;
  }
};
std::string ControlName(const Control& control);
// A button name or "lefttrigger"/"righttrigger"; INVALID_ARGUMENT listing the
// names otherwise.
StatusOr<Control> ControlFromName(std::string_view name);

// The eight directions of a stick, clockwise from up.
inline constexpr int kNumDirections = 8;
enum class Direction {
  kUp,
  kUpRight,
  kRight,
  kDownRight,
  kDown,
  kDownLeft,
  kLeft,
  kUpLeft
};
std::string_view DirectionName(Direction d);  // "up", "up_right", ...

// The action each direction of one stick makes; unset: nothing. An unset
// diagonal falls back to the nearer of its two neighbours.
struct StickMapping {
  std::array<std::optional<int>, kNumDirections> actions;
};

// The key names the keyboard mode knows: one printable ASCII character ("w",
// "1", "."), or up down left right space enter tab backspace escape, or
// ctrl-a .. ctrl-y except ctrl-c (which quits) and ctrl-h, -i, -j, -m (which
// terminals send as backspace, tab and enter).
bool IsKeyName(std::string_view key);

struct JoyMapping {
  bool require_deadman = true;  // ROS teleop_twist_joy's convention
  Control deadman{false, kButtonLeftShoulder};
  double deadzone = 0.35;          // of full deflection, radial
  double autorepeat_rate = 2.0;    // Hz a held direction is re-sent; 0: once
  double trigger_threshold = 0.5;  // a trigger counts as pressed from here
  StickMapping left_stick, right_stick;
  std::vector<std::pair<Control, Intent>> buttons;
  std::vector<std::pair<std::string, Intent>> keys;  // keyboard mode
};

// The mapping deploy/joy-default.toml writes out.
JoyMapping DefaultJoyMapping();

// Parses a mapping file's text; `origin` names it in errors. A [sticks.*],
// [buttons] or [keyboard] table present replaces that default table whole.
// INVALID_ARGUMENT naming the field for a syntax error, an unknown field, a
// value of the wrong type or out of range, an unknown action or control, and
// for stop_action (older mappings' action for a stop; a stop is Teleop's Stop).
StatusOr<JoyMapping> ParseJoyMapping(std::string_view toml_text, std::string_view origin);
// NOT_FOUND when the file cannot be read; otherwise as ParseJoyMapping.
StatusOr<JoyMapping> LoadJoyMappingFile(const std::string& path);

}  // namespace aibo::joy

#endif  // AIBO_CLIENTS_JOY_JOY_MAPPING_H_
