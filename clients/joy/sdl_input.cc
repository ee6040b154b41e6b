#include "clients/joy/sdl_input.h"

#include <SDL.h>

#include <algorithm>

namespace aibo::joy {

static_assert(kNumButtons == SDL_CONTROLLER_BUTTON_MAX);
static_assert(kNumAxes == SDL_CONTROLLER_AXIS_MAX);
static_assert(kButtonLeftShoulder == SDL_CONTROLLER_BUTTON_LEFTSHOULDER);
static_assert(kAxisLeftTrigger == SDL_CONTROLLER_AXIS_TRIGGERLEFT);
static_assert(kAxisRightY == SDL_CONTROLLER_AXIS_RIGHTY);

struct SdlPads::Impl {
  struct Pad {
    SDL_JoystickID id;
    SDL_GameController* controller;
    std::string name;
  };
  std::vector<Pad> pads;  // in plug-in order; the first is the active one

  ~Impl() {
    for (Pad& p : pads) SDL_GameControllerClose(p.controller);
    SDL_QuitSubSystem(SDL_INIT_GAMECONTROLLER);
    // SDL keeps its hints until SDL_Quit (once no subsystem is left: another
    // part of the process may still hold one), and the error buffer of a
    // thread it did not create until that thread calls SDL_TLSCleanup; the
    // pads are opened and closed on one thread, so both are freed here.
    if (SDL_WasInit(SDL_INIT_EVERYTHING) == 0) SDL_Quit();
    SDL_TLSCleanup();
  }

  // Opens the controller at a device index; true when it became the active pad.
  bool Add(int device_index) {
    SDL_GameController* c = SDL_GameControllerOpen(device_index);
    if (c == nullptr) return false;
    const SDL_JoystickID id = SDL_JoystickInstanceID(SDL_GameControllerGetJoystick(c));
    for (const Pad& p : pads) {
      if (p.id == id) {
        SDL_GameControllerClose(c);  // already open: SDL counted a second reference
        return false;
      }
    }
    const char* name = SDL_GameControllerName(c);
    pads.push_back({id, c, name != nullptr ? name : "unnamed controller"});
    return pads.size() == 1;
  }
};

StatusOr<std::unique_ptr<SdlPads>> SdlPads::Open() {
  // Read the pad with no window, and leave SIGINT/SIGTERM to the program.
  SDL_SetHint(SDL_HINT_JOYSTICK_ALLOW_BACKGROUND_EVENTS, "1");
  SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
  if (SDL_InitSubSystem(SDL_INIT_GAMECONTROLLER) != 0) {
    return UnavailableError(
        std::string("SDL cannot start its game controller support: ") + SDL_GetError());
  }
  return std::unique_ptr<SdlPads>(new SdlPads(std::make_unique<Impl>()));
}

SdlPads::SdlPads(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

SdlPads::~SdlPads() = default;

std::vector<SdlPads::Event> SdlPads::Poll(std::chrono::milliseconds timeout) {
  std::vector<Event> out;
  SDL_Event e;
  int got = SDL_WaitEventTimeout(&e, static_cast<int>(timeout.count()));
  while (got) {
    if (e.type == SDL_CONTROLLERDEVICEADDED) {
      if (impl_->Add(e.cdevice.which)) {
        out.push_back({Event::Kind::kActive, impl_->pads.front().name});
      }
    } else if (e.type == SDL_CONTROLLERDEVICEREMOVED) {
      auto& pads = impl_->pads;
      auto it = std::find_if(pads.begin(), pads.end(),
                             [&](const Impl::Pad& p) { return p.id == e.cdevice.which; });
      if (it != pads.end()) {
        const bool active = it == pads.begin();
        const std::string name = it->name;
        SDL_GameControllerClose(it->controller);
        pads.erase(it);
        if (active) {
          out.push_back({Event::Kind::kGone, name});
          if (!pads.empty()) out.push_back({Event::Kind::kActive, pads.front().name});
        }
      }
    }
    got = SDL_PollEvent(&e);
  }
  return out;
}

std::optional<PadState> SdlPads::State() const {
  if (impl_->pads.empty()) return std::nullopt;
  SDL_GameController* c = impl_->pads.front().controller;
  PadState s;
  for (int a = 0; a < kNumAxes; ++a) {
    const int raw = SDL_GameControllerGetAxis(c, static_cast<SDL_GameControllerAxis>(a));
    // -32768..32767 for sticks, 0..32767 for triggers.
    s.axes[a] = std::clamp(raw / 32767.0, -1.0, 1.0);
  }
  for (int b = 0; b < kNumButtons; ++b) {
    s.buttons[b] =
        SDL_GameControllerGetButton(c, static_cast<SDL_GameControllerButton>(b)) != 0;
  }
  return s;
}

std::vector<std::string> SdlPads::List() const {
  std::vector<std::string> lines;
  SDL_JoystickUpdate();
  for (int i = 0; i < SDL_NumJoysticks(); ++i) {
    const bool mapped = SDL_IsGameController(i) == SDL_TRUE;
    const char* name =
        mapped ? SDL_GameControllerNameForIndex(i) : SDL_JoystickNameForIndex(i);
    lines.push_back(std::to_string(i) + ": " + (name != nullptr ? name : "unnamed") +
                    (mapped
                         ? " (game controller)"
                         : " (no game controller mapping: SDL cannot tell its sticks "
                           "and buttons apart; add one with SDL_GAMECONTROLLERCONFIG)"));
  }
  return lines;
}

}  // namespace aibo::joy
