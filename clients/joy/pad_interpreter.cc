#include "clients/joy/pad_interpreter.h"

#include <cmath>

namespace aibo::joy {
namespace {

Intent Stop(std::string source) {
  Intent i;
  i.kind = IntentKind::kStop;
  i.source = std::move(source);
  return i;
}

}  // namespace

PadInterpreter::PadInterpreter(const JoyMapping* mapping) : mapping_(mapping) {}

bool PadInterpreter::enabled() const { return !mapping_->require_deadman || enabled_; }

bool PadInterpreter::Pressed(const PadState& s, const Control& c) const {
  if (c.trigger) return s.axes[c.index] >= mapping_->trigger_threshold;
  return s.buttons[c.index];
}

std::optional<Direction> PadInterpreter::DirectionOf(double x, double y) const {
  const double r = std::hypot(x, y);
  if (r <= mapping_->deadzone || r < 1e-6) return std::nullopt;
  // Compass degrees, clockwise from up.
  double compass = 90.0 - std::atan2(-y, x) * 180.0 / M_PI;
  compass = std::fmod(compass + 360.0, 360.0);
  const int sector =
      static_cast<int>(std::floor((compass + 22.5) / 45.0)) % kNumDirections;
  return static_cast<Direction>(sector);
}

std::optional<Intent> PadInterpreter::StickIntent(const PadState& s) const {
  struct Stick {
    const StickMapping* mapping;
    int x_axis, y_axis;
    const char* name;
  };
  const Stick sticks[] = {
      {&mapping_->left_stick, kAxisLeftX, kAxisLeftY, "left stick"},
      {&mapping_->right_stick, kAxisRightX, kAxisRightY, "right stick"}};
  for (const Stick& stick : sticks) {
    const double x = s.axes[stick.x_axis], y = s.axes[stick.y_axis];
    std::optional<Direction> d = DirectionOf(x, y);
    if (!d) continue;
    std::optional<int> action = stick.mapping->actions[static_cast<int>(*d)];
    if (!action && static_cast<int>(*d) % 2 == 1) {
      // An unmapped diagonal: the nearer of its two neighbours.
      d = std::abs(x) >= std::abs(y) ? (x > 0 ? Direction::kRight : Direction::kLeft)
                                     : (y < 0 ? Direction::kUp : Direction::kDown);
      action = stick.mapping->actions[static_cast<int>(*d)];
    }
    if (!action) continue;
    Intent i;
    i.kind = IntentKind::kAction;
    i.action = *action;
    i.source = std::string(stick.name) + " " + std::string(DirectionName(*d));
    return i;
  }
  return std::nullopt;
}

PadInterpreter::Output PadInterpreter::Update(const PadState& state,
                                              Clock::time_point now) {
  Output out;
  const std::string deadman = ControlName(mapping_->deadman);
  const bool held = Pressed(state, mapping_->deadman);
  if (mapping_->require_deadman && enabled_ && !held) {
    out.intents.push_back(Stop(deadman + " (dead-man) released"));
    motion_.reset();
  }
  enabled_ = held;

  for (const auto& [control, intent] : mapping_->buttons) {
    if (!Pressed(state, control) || Pressed(previous_, control)) continue;
    if (intent.kind == IntentKind::kAction && !enabled()) {
      out.notes.push_back("hold " + deadman + " (the dead-man) to " + IntentName(intent));
      continue;
    }
    Intent i = intent;
    i.source = "button " + ControlName(control);
    out.intents.push_back(std::move(i));
  }

  const std::optional<Intent> stick = StickIntent(state);
  const auto period =
      mapping_->autorepeat_rate > 0
          ? std::chrono::duration_cast<Clock::duration>(
                std::chrono::duration<double>(1.0 / mapping_->autorepeat_rate))
          : Clock::duration::zero();
  if (!stick) {
    motion_.reset();
    warned_ = false;
  } else if (!enabled()) {
    if (!warned_) {
      out.notes.push_back("hold " + deadman + " (the dead-man) to drive");
      warned_ = true;
    }
    motion_.reset();
  } else if (motion_ != stick->action) {
    out.intents.push_back(*stick);
    motion_ = stick->action;
    next_repeat_ = now + period;
  } else if (period > Clock::duration::zero() && now >= next_repeat_) {
    out.intents.push_back(*stick);
    next_repeat_ += period;
    if (next_repeat_ <= now) next_repeat_ = now + period;  // after a stall, no burst
  }
  previous_ = state;
  return out;
}

PadInterpreter::Output PadInterpreter::Disconnect() {
  Output out;
  if (enabled()) out.intents.push_back(Stop("pad unplugged"));
  previous_ = PadState{};
  enabled_ = false;
  warned_ = false;
  motion_.reset();
  return out;
}

}  // namespace aibo::joy
