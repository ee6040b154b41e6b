// Mode: how the robot and the person share control (thesis section 4.3).
//
//   idle      nothing moves; frames are only tracked.
//   teach     the robot does only what the person commands; each command
//             teaches and rewards; praise/scold make final states.
//   online    the robot acts on its policy and learns with Q(lambda); the person
//             gives only praise/scold.
//   combined  online, and a person's command overrides the policy and is learnt
//             at once (instant learning).
//   offline   the robot holds still; dreaming.
// Plain values and pure functions; thread-safe.
#ifndef AIBO_SERVER_MODE_H_
#define AIBO_SERVER_MODE_H_

#include <string_view>

#include "common/status.h"

namespace aibo::server {

enum class Mode { kIdle, kTeach, kOnline, kCombined, kOffline };

std::string_view ModeName(Mode mode);
// INVALID_ARGUMENT naming the field "mode" for an unknown name.
StatusOr<Mode> ModeFromName(std::string_view name);

// OK, or FAILED_PRECONDITION saying why `from` may not become `to`.
// `dreaming` is true while an offline dream runs; it must end first.
Status CheckModeTransition(Mode from, Mode to, bool robot_linked, bool dreaming);

// Whether a mode takes a person's action commands / praise and scolding /
// lets the policy act on its own.
bool TakesCommands(Mode mode);
bool TakesFeedback(Mode mode);
bool PolicyActs(Mode mode);

}  // namespace aibo::server

#endif  // AIBO_SERVER_MODE_H_
