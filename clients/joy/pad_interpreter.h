// PadInterpreter: turns a game controller's state over time into teleop
// intents under a JoyMapping. Pure (no SDL, no I/O, the time is passed in), so
// every rule below is unit-tested:
// - Motion (sticks and action buttons) needs the dead-man held, unless the
//   mapping says require_deadman = false. Praise, scold, episode_done, stop
//   and quit buttons work without it.
// - A stick inside the deadzone points nowhere. A stick pointing somewhere
//   sends its action when the direction changes, then again every
//   1/autorepeat_rate s while held (once when the rate is 0). The left stick
//   wins when both point.
// - Buttons act when pressed, not while held.
// - Releasing the dead-man sends exactly one stop; unplugging the pad while
//   it was driving (dead-man held, or none required) sends exactly one stop.
//
// Not thread-safe: one input loop owns it.
#ifndef AIBO_CLIENTS_JOY_PAD_INTERPRETER_H_
#define AIBO_CLIENTS_JOY_PAD_INTERPRETER_H_

#include <array>
#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "clients/joy/joy_mapping.h"

namespace aibo::joy {

// One controller's inputs, numbered as joy_mapping.h numbers them.
struct PadState {
  std::array<double, kNumAxes> axes{};  // sticks -1..1, triggers 0..1
  std::array<bool, kNumButtons> buttons{};
};

class PadInterpreter {
 public:
  using Clock = std::chrono::steady_clock;

  struct Output {
    std::vector<Intent> intents;     // to send, in order
    std::vector<std::string> notes;  // for the person, e.g. how to enable driving
  };

  // REQUIRES: mapping outlives the interpreter.
  explicit PadInterpreter(const JoyMapping* mapping);

  // The intents the pad's move from the previous state to `state` makes at
  // `now`. Call it on every input event and at least every 20 ms between
  // them, so autorepeat keeps time. REQUIRES: `now` never goes back.
  Output Update(const PadState& state, Clock::time_point now);

  // The pad is gone. One stop if it was driving; the next Update starts from
  // a released pad.
  Output Disconnect();

  // Whether motion is enabled (dead-man held, or none required).
  bool enabled() const;
  // The direction a stick points in under the mapping's deadzone; nullopt
  // inside it. `y` is positive downwards, as SDL reports it.
  std::optional<Direction> DirectionOf(double x, double y) const;

 private:
  bool Pressed(const PadState& s, const Control& c) const;
  // The action the sticks ask for now, and the control that asks.
  std::optional<Intent> StickIntent(const PadState& s) const;

  const JoyMapping* mapping_;
  PadState previous_{};
  bool enabled_ = false;       // the dead-man was held at the last Update
  bool warned_ = false;        // told to hold the dead-man, for this push of the stick
  std::optional<int> motion_;  // the action being driven (sent and autorepeated)
  Clock::time_point next_repeat_{};
};

}  // namespace aibo::joy

#endif  // AIBO_CLIENTS_JOY_PAD_INTERPRETER_H_
