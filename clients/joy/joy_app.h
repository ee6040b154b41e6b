// The input loops of aibo-joy: game controllers (SDL) or the terminal's keys,
// through the mapping, to a TeleopSession. The executable's main() parses
// flags and handles signals; tests run these loops in-process.
#ifndef AIBO_CLIENTS_JOY_JOY_APP_H_
#define AIBO_CLIENTS_JOY_JOY_APP_H_

#include <atomic>
#include <chrono>
#include <functional>
#include <string>

#include "clients/common/connection.h"
#include "clients/joy/joy_mapping.h"
#include "common/status.h"

namespace aibo::joy {

struct JoyOptions {
  clients::Connection aibod;  // address, credentials, operator token
  JoyMapping mapping = DefaultJoyMapping();
  // Prints one line; called from several threads, so it must serialise.
  std::function<void(const std::string&)> print;
  // The loop ends (sending one stop while it holds the lease) once this is set.
  // REQUIRES: not null, and outlives the loop.
  const std::atomic<bool>* stop = nullptr;
  std::chrono::milliseconds tick{20};  // input polling and heartbeat granularity
  std::chrono::milliseconds retry_interval{1000};
};

// Drives with game controllers until *stop. Ok after a requested stop;
// UNAVAILABLE when SDL cannot start; the session's fatal status when aibod
// refuses the client (bad token).
Status RunPadTeleop(const JoyOptions& options);

// Drives with the keys of the terminal on `tty_fd` until *stop or the quit
// key. FAILED_PRECONDITION when tty_fd is not a terminal; otherwise as above.
Status RunKeyboardTeleop(const JoyOptions& options, int tty_fd);

// Prints the joysticks SDL sees. UNAVAILABLE when SDL cannot start.
Status ListPads(const std::function<void(const std::string&)>& print);

// How to drive under the mapping, for the screen (sticks, buttons, dead-man).
std::string PadHelp(const JoyMapping& mapping);

}  // namespace aibo::joy

#endif  // AIBO_CLIENTS_JOY_JOY_APP_H_
