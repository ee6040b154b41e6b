// SdlPads: game controllers through SDL2's GameController API, with hot-plug
// and no window (only SDL's game controller subsystem is started, and events
// are taken while the process is in the background). Every controller plugged
// in is opened; the first one is the active pad, and when it goes the next one
// still plugged in takes over.
//
// Use from one thread (the one that calls Poll). SDL's subsystems are
// reference counted, so a test may start SDL itself and attach virtual
// joysticks from another thread while an SdlPads runs.
#ifndef AIBO_CLIENTS_JOY_SDL_INPUT_H_
#define AIBO_CLIENTS_JOY_SDL_INPUT_H_

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "clients/joy/pad_interpreter.h"
#include "common/status.h"

namespace aibo::joy {

class SdlPads {
 public:
  struct Event {
    enum class Kind {
      kActive,  // `name` is now the active pad
      kGone,    // the active pad `name` was unplugged
    };
    Kind kind;
    std::string name;
  };

  // Starts SDL's game controller subsystem. UNAVAILABLE with SDL's reason
  // when it cannot start.
  static StatusOr<std::unique_ptr<SdlPads>> Open();
  ~SdlPads();
  SdlPads(const SdlPads&) = delete;
  SdlPads& operator=(const SdlPads&) = delete;

  // Waits up to `timeout` for SDL events and handles them all; returns the
  // changes of the active pad, in order (a kGone is followed by a kActive when
  // another pad takes over).
  std::vector<Event> Poll(std::chrono::milliseconds timeout);

  // The active pad's current state; nullopt when no pad is plugged in.
  std::optional<PadState> State() const;

  // One line per joystick SDL sees: its index, name, and whether SDL knows a
  // game controller mapping for it (only those can drive).
  std::vector<std::string> List() const;

 private:
  struct Impl;
  explicit SdlPads(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace aibo::joy

#endif  // AIBO_CLIENTS_JOY_SDL_INPUT_H_
