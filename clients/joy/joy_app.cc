#include "clients/joy/joy_app.h"

#include <fstream>
#include <sstream>
#include <vector>

#include "clients/joy/keyboard_input.h"
#include "clients/joy/pad_interpreter.h"
#include "clients/joy/sdl_input.h"
#include "clients/joy/teleop_session.h"

namespace aibo::joy {
namespace {

TeleopSessionOptions SessionOptions(const JoyOptions& o) {
  TeleopSessionOptions s;
  s.aibod = o.aibod;
  s.print = o.print;
  s.retry_interval = o.retry_interval;
  return s;
}

std::string Describe(const Intent& i) {
  return "you: " + IntentName(i) + (i.source.empty() ? "" : " (" + i.source + ")");
}

std::string StickHelp(const char* name, const StickMapping& s) {
  std::string line = std::string("  ") + name + ":";
  for (int d = 0; d < kNumDirections; ++d) {
    if (!s.actions[d]) continue;
    Intent i;
    i.kind = IntentKind::kAction;
    i.action = *s.actions[d];
    line +=
        " " + std::string(DirectionName(static_cast<Direction>(d))) + "=" + IntentName(i);
  }
  return line + "\n";
}

}  // namespace

std::string PadHelp(const JoyMapping& m) {
  std::string text;
  if (m.require_deadman) {
    text += "  hold " + ControlName(m.deadman) +
            " (the dead-man) to drive; letting go stops the robot\n";
  }
  text += StickHelp("left stick", m.left_stick);
  text += StickHelp("right stick", m.right_stick);
  std::string buttons = "  buttons:";
  for (const auto& [control, intent] : m.buttons) {
    buttons += " " + ControlName(control) + "=" + IntentName(intent);
  }
  return text + buttons + "\n";
}

Status RunPadTeleop(const JoyOptions& options) {
  StatusOr<std::unique_ptr<SdlPads>> pads = SdlPads::Open();
  if (!pads.ok()) return pads.status();
  TeleopSession session(SessionOptions(options));
  session.Start();
  PadInterpreter interpreter(&options.mapping);
  options.print(
      "aibo-joy: waiting for a game controller (aibo-joy --list shows what SDL "
      "sees; --keyboard drives with the keys)");
  std::string last_motion;  // the stick intent last shown, so autorepeat stays quiet
  auto act = [&](const PadInterpreter::Output& out) {
    for (const std::string& note : out.notes) options.print(note);
    for (const Intent& i : out.intents) {
      const bool from_stick = i.source.find("stick") != std::string::npos;
      const std::string line = Describe(i);
      if (!from_stick || line != last_motion) options.print(line);
      last_motion = from_stick ? line : "";
      session.Send(i);
    }
  };
  Status result;
  while (!options.stop->load()) {
    for (const SdlPads::Event& e : (*pads)->Poll(options.tick)) {
      if (e.kind == SdlPads::Event::Kind::kGone) {
        options.print("pad unplugged: " + e.name);
        act(interpreter.Disconnect());
      } else {
        std::string help = PadHelp(options.mapping);
        help.pop_back();  // the final newline: print adds its own
        options.print("driving with " + e.name + ":\n" + help);
      }
    }
    if (std::optional<PadState> state = (*pads)->State()) {
      act(interpreter.Update(*state, PadInterpreter::Clock::now()));
    }
    session.KeepAlive();
    result = session.fatal();
    if (!result.ok()) break;
  }
  session.Close(/*stop=*/result.ok());
  return result;
}

Status RunKeyboardTeleop(const JoyOptions& options, int tty_fd) {
  StatusOr<std::unique_ptr<RawTerminal>> term = RawTerminal::Enter(tty_fd);
  if (!term.ok()) return term.status();
  TeleopSession session(SessionOptions(options));
  session.Start();
  std::string help = KeyHelp(options.mapping);
  help.pop_back();  // the final newline: print adds its own
  options.print("aibo-joy keyboard mode; each key acts once, space stops:\n" + help);
  Status result;
  bool quit = false;
  while (!quit && !options.stop->load()) {
    StatusOr<std::string> bytes = (*term)->Read(static_cast<int>(options.tick.count()));
    if (!bytes.ok()) {
      options.print("aibo-joy: " + bytes.status().message() + "; quitting");
      break;
    }
    for (const std::string& key : DecodeKeys(*bytes)) {
      std::optional<Intent> intent = KeyIntent(options.mapping, key);
      if (!intent) {
        options.print("key " + key + " does nothing (the keys are listed above)");
        continue;
      }
      if (intent->kind == IntentKind::kQuit) {
        quit = true;
        break;
      }
      options.print(Describe(*intent));
      session.Send(*intent);
    }
    session.KeepAlive();
    result = session.fatal();
    if (!result.ok()) break;
  }
  session.Close(/*stop=*/result.ok());
  return result;
}

Status ListPads(const std::function<void(const std::string&)>& print) {
  StatusOr<std::unique_ptr<SdlPads>> pads = SdlPads::Open();
  if (!pads.ok()) return pads.status();
  const std::vector<std::string> lines = (*pads)->List();
  if (lines.empty()) print("no joystick or game controller found");
  for (const std::string& l : lines) print(l);
  return Status::Ok();
}

}  // namespace aibo::joy
