// The keyboard mode of aibo-joy, for people without a pad: a terminal in raw
// mode, keys decoded into the names joy_mapping.h's IsKeyName() accepts, and
// each key press one intent under the mapping's [keyboard] table. A terminal
// reports presses, not releases, so there is no dead-man: every key acts once
// (holding a key repeats it at the terminal's own rate) and space stops.
//
// DecodeKeys, KeyIntent and KeyHelp are pure. RawTerminal changes a terminal's
// settings and must be used from one thread.
#ifndef AIBO_CLIENTS_JOY_KEYBOARD_INPUT_H_
#define AIBO_CLIENTS_JOY_KEYBOARD_INPUT_H_

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "clients/joy/joy_mapping.h"
#include "common/status.h"

namespace aibo::joy {

// The keys in one read from the terminal, in order. Arrow keys (ESC [ A or
// ESC O A) become up/down/right/left; an ESC that ends the read is "escape";
// other escape sequences (function keys, modified arrows) are dropped, as are
// bytes outside ASCII. A printable character is itself; CR and LF are
// "enter", 0x7f and 0x08 "backspace", control bytes "ctrl-x".
std::vector<std::string> DecodeKeys(std::string_view bytes);

// The intent `key` makes under the mapping; nullopt when it maps to nothing.
std::optional<Intent> KeyIntent(const JoyMapping& mapping, std::string_view key);

// The keys and what they do, a few to a line, for the screen.
std::string KeyHelp(const JoyMapping& mapping);

// A terminal in raw mode (no echo, no line editing; Ctrl-C still raises
// SIGINT) until destroyed, which restores its settings.
class RawTerminal {
 public:
  // FAILED_PRECONDITION when fd is not a terminal.
  static StatusOr<std::unique_ptr<RawTerminal>> Enter(int fd);
  ~RawTerminal();
  RawTerminal(const RawTerminal&) = delete;
  RawTerminal& operator=(const RawTerminal&) = delete;

  // Waits up to timeout_ms for bytes and returns what arrived ("" on timeout);
  // UNAVAILABLE when the terminal is gone (end of file, hang-up).
  StatusOr<std::string> Read(int timeout_ms);

 private:
  struct Saved;
  RawTerminal(int fd, std::unique_ptr<Saved> saved);
  int fd_;
  std::unique_ptr<Saved> saved_;
};

}  // namespace aibo::joy

#endif  // AIBO_CLIENTS_JOY_KEYBOARD_INPUT_H_
