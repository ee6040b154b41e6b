#include "server/mode.h"

#include <string>

#include "common/quote.h"

namespace aibo::server {

std::string_view ModeName(Mode mode) {
  switch (mode) {
    case Mode::kIdle:
      return "idle";
    case Mode::kTeach:
      return "teach";
    case Mode::kOnline:
      return "online";
    case Mode::kCombined:
      return "combined";
    case Mode::kOffline:
      return "offline";
  }
  return "idle";
}

StatusOr<Mode> ModeFromName(std::string_view name) {
  for (Mode m :
       {Mode::kIdle, Mode::kTeach, Mode::kOnline, Mode::kCombined, Mode::kOffline}) {
    if (ModeName(m) == name) return m;
  }
  return InvalidArgumentError("mode: unknown mode '" + QuoteForError(name) +
                              "' (expected idle, teach, online, combined or offline)");
}

Status CheckModeTransition(Mode from, Mode to, bool robot_linked, bool dreaming) {
  if (from == to) return Status::Ok();
  if (from == Mode::kOffline && dreaming) {
    return FailedPreconditionError(
        "mode: cannot leave offline while dreaming; cancel it first");
  }
  // The policy needs sensor frames to act on; without a robot it would stall.
  if (PolicyActs(to) && !robot_linked) {
    return FailedPreconditionError("mode: " + std::string(ModeName(to)) +
                                   " needs a robot link and none is connected");
  }
  return Status::Ok();
}

bool TakesCommands(Mode mode) { return mode == Mode::kTeach || mode == Mode::kCombined; }
bool TakesFeedback(Mode mode) {
  return mode == Mode::kTeach || mode == Mode::kOnline || mode == Mode::kCombined;
}
bool PolicyActs(Mode mode) { return mode == Mode::kOnline || mode == Mode::kCombined; }

}  // namespace aibo::server
