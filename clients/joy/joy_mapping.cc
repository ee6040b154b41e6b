#include "clients/joy/joy_mapping.h"

#include <toml++/toml.h>

#include <fstream>
#include <span>
#include <sstream>

#include "learning/actions.h"

namespace aibo::joy {
namespace {

constexpr std::array<std::string_view, kNumButtons> kButtonNames = {"a",
                                                                    "b",
                                                                    "x",
                                                                    "y",
                                                                    "back",
                                                                    "guide",
                                                                    "start",
                                                                    "leftstick",
                                                                    "rightstick",
                                                                    "leftshoulder",
                                                                    "rightshoulder",
                                                                    "dpup",
                                                                    "dpdown",
                                                                    "dpleft",
                                                                    "dpright",
                                                                    "misc1",
                                                                    "paddle1",
                                                                    "paddle2",
                                                                    "paddle3",
                                                                    "paddle4",
                                                                    "touchpad"};
constexpr std::array<std::string_view, kNumAxes> kAxisNames = {
    "leftx", "lefty", "rightx", "righty", "lefttrigger", "righttrigger"};
constexpr std::array<std::string_view, kNumDirections> kDirectionNames = {
    "up", "up_right", "right", "down_right", "down", "down_left", "left", "up_left"};
constexpr std::array<std::string_view, 9> kSpecialKeys = {
    "up", "down", "left", "right", "space", "enter", "tab", "backspace", "escape"};

int Action(learning::ActionId id) { return static_cast<int>(id); }

Intent ActionIntent(learning::ActionId id) {
  Intent i;
  i.kind = IntentKind::kAction;
  i.action = Action(id);
  return i;
}

Intent KindIntent(IntentKind kind) {
  Intent i;
  i.kind = kind;
  return i;
}

std::string Joined(std::span<const std::string_view> words) {
  std::string s;
  for (std::string_view w : words) {
    if (!s.empty()) s += ", ";
    s += w;
  }
  return s;
}

std::string Where(std::string_view origin, const toml::node& n) {
  std::string s(origin);
  s += ":" + std::to_string(n.source().begin.line);
  return s;
}

// One field's error: "file:line: path: message".
Status FieldError(std::string_view origin, const toml::node& n, std::string_view path,
                  std::string_view message) {
  return InvalidArgumentError(Where(origin, n) + ": " + std::string(path) + ": " +
                              std::string(message));
}

StatusOr<Intent> ParseIntent(std::string_view origin, const toml::node& n,
                             std::string_view path) {
  std::optional<std::string> word = n.value<std::string>();
  if (!word) return FieldError(origin, n, path, "must be a string (an action or intent)");
  StatusOr<Intent> intent = IntentFromName(*word);
  if (!intent.ok()) return FieldError(origin, n, path, intent.status().message());
  return intent;
}

Status ParseStick(std::string_view origin, const toml::table& t, std::string_view path,
                  StickMapping* out) {
  StickMapping stick;
  for (auto&& [key, node] : t) {
    const std::string field = std::string(path) + "." + std::string(key.str());
    int d = 0;
    while (d < kNumDirections && kDirectionNames[d] != key.str()) ++d;
    if (d == kNumDirections) {
      return FieldError(origin, node, field,
                        "unknown direction; directions are " + Joined(kDirectionNames));
    }
    StatusOr<Intent> intent = ParseIntent(origin, node, field);
    if (!intent.ok()) return intent.status();
    if (intent->kind != IntentKind::kAction) {
      return FieldError(origin, node, field,
                        "'" + IntentName(*intent) +
                            "' is not an action; stick directions make actions (put "
                            "praise, scold, stop and episode_done on buttons)");
    }
    stick.actions[d] = intent->action;
  }
  *out = stick;
  return Status::Ok();
}

template <typename T>
Status ReadNumber(std::string_view origin, const toml::table& root, std::string_view key,
                  double lo, double hi, T* out) {
  const toml::node* n = root.get(key);
  if (n == nullptr) return Status::Ok();
  std::optional<double> v = n->is_number() ? n->value<double>() : std::nullopt;
  if (!v) return FieldError(origin, *n, key, "must be a number");
  if (!(*v >= lo && *v <= hi)) {
    std::ostringstream m;
    m << "must be in [" << lo << ", " << hi << "], not " << *v;
    return FieldError(origin, *n, key, m.str());
  }
  *out = static_cast<T>(*v);
  return Status::Ok();
}

Status ParseRoot(std::string_view origin, const toml::table& root, JoyMapping* m) {
  static constexpr std::array<std::string_view, 8> kFields = {
      "require_deadman",   "deadman", "deadzone", "autorepeat_rate",
      "trigger_threshold", "sticks",  "buttons",  "keyboard"};
  for (auto&& [key, node] : root) {
    // Mappings written before aibod's Teleop had a stop of its own.
    if (key.str() == "stop_action") {
      return FieldError(origin, node, key.str(),
                        "is no longer a field: a stop is now sent as aibod's Teleop "
                        "Stop (the robot abandons its action at once), not as an "
                        "action; delete this line");
    }
    bool known = false;
    for (std::string_view f : kFields) known = known || f == key.str();
    if (!known) {
      return FieldError(origin, node, key.str(),
                        "unknown field; the fields are " + Joined(kFields));
    }
  }
  if (const toml::node* n = root.get("require_deadman")) {
    // is_boolean: value<bool>() would take 1 for true.
    if (!n->is_boolean()) {
      return FieldError(origin, *n, "require_deadman", "must be true or false");
    }
    m->require_deadman = *n->value<bool>();
  }
  if (const toml::node* n = root.get("deadman")) {
    std::optional<std::string> v = n->value<std::string>();
    if (!v) return FieldError(origin, *n, "deadman", "must be a string (a button name)");
    StatusOr<Control> c = ControlFromName(*v);
    if (!c.ok()) return FieldError(origin, *n, "deadman", c.status().message());
    m->deadman = *c;
  }
  AIBO_RETURN_IF_ERROR(ReadNumber(origin, root, "deadzone", 0.0, 0.95, &m->deadzone));
  AIBO_RETURN_IF_ERROR(
      ReadNumber(origin, root, "autorepeat_rate", 0.0, 50.0, &m->autorepeat_rate));
  AIBO_RETURN_IF_ERROR(
      ReadNumber(origin, root, "trigger_threshold", 0.05, 1.0, &m->trigger_threshold));
  if (const toml::node* n = root.get("sticks")) {
    const toml::table* sticks = n->as_table();
    if (sticks == nullptr) return FieldError(origin, *n, "sticks", "must be a table");
    for (auto&& [key, node] : *sticks) {
      const std::string path = "sticks." + std::string(key.str());
      const toml::table* t = node.as_table();
      if (t == nullptr) return FieldError(origin, node, path, "must be a table");
      if (key.str() == "left") {
        AIBO_RETURN_IF_ERROR(ParseStick(origin, *t, path, &m->left_stick));
      } else if (key.str() == "right") {
        AIBO_RETURN_IF_ERROR(ParseStick(origin, *t, path, &m->right_stick));
      } else {
        return FieldError(origin, node, path,
                          "unknown stick; the sticks are left, right");
      }
    }
  }
  if (const toml::node* n = root.get("buttons")) {
    const toml::table* t = n->as_table();
    if (t == nullptr) return FieldError(origin, *n, "buttons", "must be a table");
    m->buttons.clear();
    for (auto&& [key, node] : *t) {
      const std::string path = "buttons." + std::string(key.str());
      StatusOr<Control> c = ControlFromName(key.str());
      if (!c.ok()) return FieldError(origin, node, path, c.status().message());
      StatusOr<Intent> intent = ParseIntent(origin, node, path);
      if (!intent.ok()) return intent.status();
      m->buttons.emplace_back(*c, *intent);
    }
  }
  if (const toml::node* n = root.get("keyboard")) {
    const toml::table* t = n->as_table();
    if (t == nullptr) return FieldError(origin, *n, "keyboard", "must be a table");
    m->keys.clear();
    for (auto&& [key, node] : *t) {
      const std::string path = "keyboard." + std::string(key.str());
      if (!IsKeyName(key.str())) {
        return FieldError(origin, node, path,
                          "unknown key; keys are one printable character, " +
                              Joined(kSpecialKeys) +
                              ", or ctrl-a .. ctrl-y but ctrl-c, -h, -i, -j, -m");
      }
      StatusOr<Intent> intent = ParseIntent(origin, node, path);
      if (!intent.ok()) return intent.status();
      m->keys.emplace_back(std::string(key.str()), *intent);
    }
  }
  if (m->require_deadman) {
    for (const auto& [control, intent] : m->buttons) {
      if (control == m->deadman) {
        return InvalidArgumentError(std::string(origin) + ": buttons." +
                                    ControlName(control) +
                                    ": is the dead-man button and cannot also map to '" +
                                    IntentName(intent) + "'");
      }
    }
  }
  return Status::Ok();
}

}  // namespace

std::string IntentName(const Intent& intent) {
  switch (intent.kind) {
    case IntentKind::kAction:
      return std::string(
          learning::ActionName(static_cast<learning::ActionId>(intent.action)));
    case IntentKind::kPraise:
      return "praise";
    case IntentKind::kScold:
      return "scold";
    case IntentKind::kEpisodeDone:
      return "episode_done";
    case IntentKind::kStop:
      return "stop";
    case IntentKind::kQuit:
      return "quit";
  }
  return "unknown";
}

StatusOr<Intent> IntentFromName(std::string_view name) {
  if (name == "praise") return KindIntent(IntentKind::kPraise);
  if (name == "scold") return KindIntent(IntentKind::kScold);
  if (name == "episode_done") return KindIntent(IntentKind::kEpisodeDone);
  if (name == "stop") return KindIntent(IntentKind::kStop);
  if (name == "quit") return KindIntent(IntentKind::kQuit);
  StatusOr<learning::ActionId> a = learning::ActionFromName(name);
  if (!a.ok()) {
    return InvalidArgumentError("'" + std::string(name) +
                                "' is neither an action (snake_case, e.g. walk_forward, "
                                "sit_down) nor one of praise, scold, episode_done, stop, "
                                "quit");
  }
  return ActionIntent(*a);
}

std::string_view ButtonName(int button) {
  return button >= 0 && button < kNumButtons ? kButtonNames[button] : "";
}

std::string_view AxisName(int axis) {
  return axis >= 0 && axis < kNumAxes ? kAxisNames[axis] : "";
}

std::string ControlName(const Control& control) {
  return std::string(control.trigger ? AxisName(control.index)
                                     : ButtonName(control.index));
}

StatusOr<Control> ControlFromName(std::string_view name) {
  for (int b = 0; b < kNumButtons; ++b) {
    if (kButtonNames[b] == name) return Control{false, b};
  }
  if (name == "lefttrigger") return Control{true, kAxisLeftTrigger};
  if (name == "righttrigger") return Control{true, kAxisRightTrigger};
  return InvalidArgumentError("unknown button '" + std::string(name) + "'; buttons are " +
                              Joined(kButtonNames) + ", lefttrigger, righttrigger");
}

std::string_view DirectionName(Direction d) {
  return kDirectionNames[static_cast<int>(d)];
}

bool IsKeyName(std::string_view key) {
  if (key.size() == 1) return key[0] > ' ' && key[0] < 0x7f;
  for (std::string_view k : kSpecialKeys) {
    if (k == key) return true;
  }
  // Ctrl-C and Ctrl-Z signal; Ctrl-H, -I, -J, -M are backspace, tab and enter.
  static constexpr std::string_view kNotCtrl = "chijmz";
  return key.size() == 6 && key.substr(0, 5) == "ctrl-" && key[5] >= 'a' &&
         key[5] <= 'z' && kNotCtrl.find(key[5]) == std::string_view::npos;
}

JoyMapping DefaultJoyMapping() {
  using learning::ActionId;
  JoyMapping m;
  auto stick = [](std::array<ActionId, kNumDirections> a) {
    StickMapping s;
    for (int d = 0; d < kNumDirections; ++d) s.actions[d] = Action(a[d]);
    return s;
  };
  // Clockwise from up, as Direction.
  m.left_stick = stick({ActionId::kWalkForward, ActionId::kWalkForwardRight,
                        ActionId::kTurnRight, ActionId::kWalkBackwardRight,
                        ActionId::kWalkBackward, ActionId::kWalkBackwardLeft,
                        ActionId::kTurnLeft, ActionId::kWalkForwardLeft});
  m.right_stick =
      stick({ActionId::kLookUp, ActionId::kLookUpRight, ActionId::kLookRight,
             ActionId::kLookDownRight, ActionId::kLookDown, ActionId::kLookDownLeft,
             ActionId::kLookLeft, ActionId::kLookUpLeft});
  auto button = [&m](std::string_view name, Intent intent) {
    m.buttons.emplace_back(*ControlFromName(name), std::move(intent));
  };
  button("a", ActionIntent(ActionId::kSitDown));
  button("b", ActionIntent(ActionId::kStandUp));
  button("x", ActionIntent(ActionId::kLieDown));
  button("y", ActionIntent(ActionId::kSearchPinkBall));
  button("dpleft", ActionIntent(ActionId::kSingHappySong));
  button("dpright", ActionIntent(ActionId::kSingSadSong));
  button("dpup", ActionIntent(ActionId::kLookAhead));
  button("dpdown", ActionIntent(ActionId::kDoNothing));
  button("rightshoulder", KindIntent(IntentKind::kPraise));
  button("righttrigger", KindIntent(IntentKind::kScold));
  button("start", KindIntent(IntentKind::kEpisodeDone));
  button("back", KindIntent(IntentKind::kStop));

  auto key = [&m](std::string_view name, Intent intent) {
    m.keys.emplace_back(std::string(name), std::move(intent));
  };
  key("w", ActionIntent(ActionId::kWalkForward));
  key("s", ActionIntent(ActionId::kWalkBackward));
  key("a", ActionIntent(ActionId::kTurnLeft));
  key("d", ActionIntent(ActionId::kTurnRight));
  key("q", ActionIntent(ActionId::kWalkForwardLeft));
  key("e", ActionIntent(ActionId::kWalkForwardRight));
  key("z", ActionIntent(ActionId::kWalkBackwardLeft));
  key("c", ActionIntent(ActionId::kWalkBackwardRight));
  key("up", ActionIntent(ActionId::kWalkForward));
  key("down", ActionIntent(ActionId::kWalkBackward));
  key("left", ActionIntent(ActionId::kTurnLeft));
  key("right", ActionIntent(ActionId::kTurnRight));
  key("i", ActionIntent(ActionId::kLookUp));
  key("k", ActionIntent(ActionId::kLookDown));
  key("j", ActionIntent(ActionId::kLookLeft));
  key("l", ActionIntent(ActionId::kLookRight));
  key("u", ActionIntent(ActionId::kLookUpLeft));
  key("o", ActionIntent(ActionId::kLookUpRight));
  key("m", ActionIntent(ActionId::kLookDownLeft));
  key(".", ActionIntent(ActionId::kLookDownRight));
  key("h", ActionIntent(ActionId::kLookAhead));
  key("1", ActionIntent(ActionId::kSitDown));
  key("2", ActionIntent(ActionId::kStandUp));
  key("3", ActionIntent(ActionId::kLieDown));
  key("4", ActionIntent(ActionId::kSearchPinkBall));
  key("5", ActionIntent(ActionId::kSingHappySong));
  key("6", ActionIntent(ActionId::kSingSadSong));
  key("0", ActionIntent(ActionId::kDoNothing));
  key("space", KindIntent(IntentKind::kStop));
  key("p", KindIntent(IntentKind::kPraise));
  key("n", KindIntent(IntentKind::kScold));
  key("enter", KindIntent(IntentKind::kEpisodeDone));
  key("escape", KindIntent(IntentKind::kQuit));
  return m;
}

StatusOr<JoyMapping> ParseJoyMapping(std::string_view toml_text,
                                     std::string_view origin) {
  toml::table root;
  try {
    root = toml::parse(toml_text, origin);
  } catch (const toml::parse_error& e) {
    return InvalidArgumentError(std::string(origin) + ":" +
                                std::to_string(e.source().begin.line) + ": " +
                                std::string(e.description()));
  }
  JoyMapping m = DefaultJoyMapping();
  AIBO_RETURN_IF_ERROR(ParseRoot(origin, root, &m));
  return m;
}

StatusOr<JoyMapping> LoadJoyMappingFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    return NotFoundError("cannot read the mapping file '" + path +
                         "'; pass --config FILE naming a readable TOML file (see "
                         "deploy/joy-default.toml)");
  }
  std::stringstream text;
  text << in.rdbuf();
  return ParseJoyMapping(text.str(), path);
}

}  // namespace aibo::joy
