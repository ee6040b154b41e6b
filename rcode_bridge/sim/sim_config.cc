#include "rcode_bridge/sim/sim_config.h"

#include <toml++/toml.h>

#include <charconv>
#include <cmath>
#include <filesystem>

#include "common/toml_keys.h"

namespace aibo::sim {

namespace {

std::optional<double> ParseDouble(std::string_view s) {
  double v = 0;
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, v);
  if (s.empty() || ec != std::errc() || ptr != end || !std::isfinite(v))
    return std::nullopt;
  return v;
}

SimMillis SecondsToMs(double s) {
  return static_cast<SimMillis>(std::llround(s * 1000.0));
}

// Reads a number (integer or float) at key into *out if present.
Status ReadNumber(const toml::table& t, std::string_view key, double* out) {
  const toml::node* node = t.get(key);
  if (node == nullptr) return Status::Ok();
  const std::optional<double> v = node->value<double>();
  if (!v || !std::isfinite(*v)) {
    return InvalidArgumentError("'" + std::string(key) + "' must be a number");
  }
  *out = *v;
  return Status::Ok();
}

// Reads an integer in [min, max] at key into *out if present; the error names
// the key as `what` (e.g. "limits.max_variables") and the range.
Status ReadInteger(const toml::table& t, std::string_view key, std::string_view what,
                   int64_t min, int64_t max, int64_t* out) {
  const toml::node* node = t.get(key);
  if (node == nullptr) return Status::Ok();
  const std::optional<int64_t> v = node->value_exact<int64_t>();
  if (!v || *v < min || *v > max) {
    return InvalidArgumentError("'" + std::string(what) + "' must be an integer " +
                                std::to_string(min) + ".." + std::to_string(max));
  }
  *out = *v;
  return Status::Ok();
}

Status ReadBool(const toml::table& t, std::string_view key, bool* out) {
  const toml::node* node = t.get(key);
  if (node == nullptr) return Status::Ok();
  if (!node->is_boolean()) {
    return InvalidArgumentError("'" + std::string(key) + "' must be true or false");
  }
  *out = node->value<bool>().value_or(*out);
  return Status::Ok();
}

Status ParseEvent(const toml::table& t, ScriptedEvent* e) {
  double at_s = 0;
  AIBO_RETURN_IF_ERROR(ReadNumber(t, "at_s", &at_s));
  if (at_s < 0) return InvalidArgumentError("event 'at_s' must be >= 0");
  e->at_ms = SecondsToMs(at_s);
  if (const auto say = t["say"].value<int64_t>()) {
    e->kind = ScriptedEvent::Kind::kSay;
    e->voice_id = static_cast<int>(*say);
    return Status::Ok();
  }
  if (const auto touch = t["touch"].value<std::string>()) {
    if (*touch == "head_pat") {
      e->kind = ScriptedEvent::Kind::kPatHead;
    } else if (*touch == "head_hit") {
      e->kind = ScriptedEvent::Kind::kHitHead;
    } else if (*touch == "back") {
      e->kind = ScriptedEvent::Kind::kPressBack;
    } else {
      return InvalidArgumentError("event 'touch' must be head_pat, head_hit or back");
    }
    return Status::Ok();
  }
  if (const toml::array* ball = t["ball"].as_array()) {
    if (ball->size() != 2 || !(*ball)[0].value<double>() || !(*ball)[1].value<double>()) {
      return InvalidArgumentError("event 'ball' must be [x_mm, y_mm]");
    }
    e->kind = ScriptedEvent::Kind::kPlaceBall;
    e->ball = Point{*(*ball)[0].value<double>(), *(*ball)[1].value<double>()};
    return Status::Ok();
  }
  if (t["remove_ball"].value_or(false)) {
    e->kind = ScriptedEvent::Kind::kRemoveBall;
    return Status::Ok();
  }
  return InvalidArgumentError("event needs say, touch, ball or remove_ball");
}

// [limits]: what one client may make the simulator hold (the flags of the
// same names override them).
Status ApplyLimits(const toml::table& l, SimConfig* c) {
  int64_t variables = static_cast<int64_t>(c->server.interpreter.max_user_variables);
  AIBO_RETURN_IF_ERROR(ReadInteger(l, "max_variables", "limits.max_variables", 1,
                                   int64_t{1} << 32, &variables));
  c->server.interpreter.max_user_variables = static_cast<size_t>(variables);
  int64_t queued = static_cast<int64_t>(c->world.max_queued_actions);
  AIBO_RETURN_IF_ERROR(ReadInteger(l, "max_queued_actions", "limits.max_queued_actions",
                                   1, int64_t{1} << 32, &queued));
  c->world.max_queued_actions = static_cast<size_t>(queued);
  int64_t kib = static_cast<int64_t>(c->server.max_unsent_reply_bytes / 1024);
  AIBO_RETURN_IF_ERROR(ReadInteger(l, "reply_buffer_kib", "limits.reply_buffer_kib", 1,
                                   int64_t{1} << 30, &kib));
  c->server.max_unsent_reply_bytes = static_cast<size_t>(kib) * 1024;
  double idle_s = static_cast<double>(c->server.idle_timeout.count()) / 1000.0;
  AIBO_RETURN_IF_ERROR(ReadNumber(l, "idle_timeout_s", &idle_s));
  if (idle_s < 0 || idle_s > 1e6)
    return InvalidArgumentError("'limits.idle_timeout_s' must be 0..1e6 (0 = never)");
  c->server.idle_timeout = std::chrono::milliseconds(std::llround(idle_s * 1000.0));
  return Status::Ok();
}

Status ApplyTable(const toml::table& root, SimConfig* c) {
  AIBO_RETURN_IF_ERROR(
      CheckKnownKeys(root, "",
                     {"seed", "speed", "server", "limits", "yard", "ball", "robot",
                      "noise", "busy_lab", "clock", "event"}));
  if (const toml::node* seed = root.get("seed")) {
    const auto v = seed->value<int64_t>();
    if (!v || *v < 0) return InvalidArgumentError("'seed' must be an integer >= 0");
    c->world.seed = static_cast<uint64_t>(*v);
  }
  if (const toml::node* speed = root.get("speed")) {
    if (const auto text = speed->value<std::string>()) {
      AIBO_ASSIGN_OR_RETURN(c->speed, ParseSpeed(*text));
    } else {
      const auto v = speed->value<double>();
      if (!v || !(*v > 0) || !std::isfinite(*v)) {
        return InvalidArgumentError("'speed' must be a positive number or \"max\"");
      }
      c->speed = *v;
    }
  }
  AIBO_ASSIGN_OR_RETURN(const toml::table* s,
                        KnownSection(root, "server", {"port", "bind"}));
  if (s != nullptr) {
    int64_t port = c->server.port;
    AIBO_RETURN_IF_ERROR(ReadInteger(*s, "port", "server.port", 0, 65535, &port));
    c->server.port = static_cast<uint16_t>(port);
    if (const toml::node* bind = s->get("bind")) {
      const auto v = bind->value<std::string>();
      if (!v) return InvalidArgumentError("'server.bind' must be a string");
      c->server.bind_address = *v;
    }
  }
  AIBO_ASSIGN_OR_RETURN(const toml::table* l,
                        KnownSection(root, "limits",
                                     {"max_variables", "max_queued_actions",
                                      "reply_buffer_kib", "idle_timeout_s"}));
  if (l != nullptr) {
    AIBO_RETURN_IF_ERROR(ApplyLimits(*l, c));
  }
  AIBO_ASSIGN_OR_RETURN(
      const toml::table* y,
      KnownSection(root, "yard", {"width_mm", "depth_mm", "wall_height_mm"}));
  if (y != nullptr) {
    AIBO_RETURN_IF_ERROR(ReadNumber(*y, "width_mm", &c->world.yard.width_mm));
    AIBO_RETURN_IF_ERROR(ReadNumber(*y, "depth_mm", &c->world.yard.depth_mm));
    AIBO_RETURN_IF_ERROR(ReadNumber(*y, "wall_height_mm", &c->world.yard.wall_height_mm));
  }
  AIBO_ASSIGN_OR_RETURN(const toml::table* b,
                        KnownSection(root, "ball", {"present", "x_mm", "y_mm"}));
  if (b != nullptr) {
    bool present = c->world.ball.has_value();
    AIBO_RETURN_IF_ERROR(ReadBool(*b, "present", &present));
    Point p = c->world.ball.value_or(WorldOptions{}.ball.value());
    AIBO_RETURN_IF_ERROR(ReadNumber(*b, "x_mm", &p.x_mm));
    AIBO_RETURN_IF_ERROR(ReadNumber(*b, "y_mm", &p.y_mm));
    c->world.ball = present ? std::optional<Point>(p) : std::nullopt;
  }
  AIBO_ASSIGN_OR_RETURN(const toml::table* r,
                        KnownSection(root, "robot", {"x_mm", "y_mm", "heading_deg"}));
  if (r != nullptr) {
    Pose& p = c->world.robot.start_pose;
    AIBO_RETURN_IF_ERROR(ReadNumber(*r, "x_mm", &p.x_mm));
    AIBO_RETURN_IF_ERROR(ReadNumber(*r, "y_mm", &p.y_mm));
    AIBO_RETURN_IF_ERROR(ReadNumber(*r, "heading_deg", &p.heading_deg));
  }
  AIBO_ASSIGN_OR_RETURN(const toml::table* n, KnownSection(root, "noise", {"scale"}));
  if (n != nullptr) {
    AIBO_RETURN_IF_ERROR(ReadNumber(*n, "scale", &c->noise_scale));
    if (c->noise_scale < 0) return InvalidArgumentError("'noise.scale' must be >= 0");
  }
  AIBO_ASSIGN_OR_RETURN(
      const toml::table* busy,
      KnownSection(root, "busy_lab",
                   {"enabled", "ball_moves_per_minute", "false_voices_per_minute"}));
  if (busy != nullptr) {
    BusyLabOptions& bl = c->world.busy_lab;
    AIBO_RETURN_IF_ERROR(ReadBool(*busy, "enabled", &bl.enabled));
    AIBO_RETURN_IF_ERROR(
        ReadNumber(*busy, "ball_moves_per_minute", &bl.ball_moves_per_minute));
    AIBO_RETURN_IF_ERROR(
        ReadNumber(*busy, "false_voices_per_minute", &bl.false_voices_per_minute));
    if (bl.ball_moves_per_minute < 0 || bl.false_voices_per_minute < 0) {
      return InvalidArgumentError("busy_lab rates must be >= 0");
    }
  }
  AIBO_ASSIGN_OR_RETURN(const toml::table* k,
                        KnownSection(root, "clock", {"start_hour"}));
  if (k != nullptr) {
    double hour = static_cast<double>(c->world.clock_start_s) / 3600.0;
    AIBO_RETURN_IF_ERROR(ReadNumber(*k, "start_hour", &hour));
    if (hour < 0 || hour >= 24)
      return InvalidArgumentError("'clock.start_hour' must be 0..23");
    c->world.clock_start_s = static_cast<int64_t>(hour * 3600.0);
  }
  if (const toml::node* events = root.get("event")) {
    const toml::array* list = events->as_array();
    if (list == nullptr)
      return InvalidArgumentError("'event' must be an array of tables");
    for (const toml::node& node : *list) {
      const toml::table* t = node.as_table();
      if (t == nullptr) return InvalidArgumentError("each [[event]] must be a table");
      AIBO_RETURN_IF_ERROR(
          CheckKnownKeys(*t, "event", {"at_s", "say", "touch", "ball", "remove_ball"}));
      ScriptedEvent e;
      AIBO_RETURN_IF_ERROR(ParseEvent(*t, &e));
      c->script.push_back(e);
    }
  }
  return Status::Ok();
}

}  // namespace

StatusOr<double> ParseSpeed(std::string_view text) {
  if (text == "max") return 0.0;
  const auto v = ParseDouble(text);
  if (!v || *v <= 0) {
    return InvalidArgumentError("speed must be a positive number or 'max', got '" +
                                std::string(text) + "'");
  }
  return *v;
}

StatusOr<Point> ParsePoint(std::string_view text) {
  const size_t comma = text.find(',');
  if (comma == std::string_view::npos) {
    return InvalidArgumentError("expected x,y in mm, got '" + std::string(text) + "'");
  }
  const auto x = ParseDouble(text.substr(0, comma));
  const auto y = ParseDouble(text.substr(comma + 1));
  if (!x || !y)
    return InvalidArgumentError("expected x,y in mm, got '" + std::string(text) + "'");
  return Point{*x, *y};
}

StatusOr<ScriptedEvent> ParseScriptedEvent(ScriptedEvent::Kind kind,
                                           std::string_view text) {
  const size_t colon = text.find(':');
  const bool needs_arg =
      kind == ScriptedEvent::Kind::kSay || kind == ScriptedEvent::Kind::kPlaceBall;
  if (needs_arg != (colon != std::string_view::npos)) {
    return InvalidArgumentError(
        needs_arg ? "expected T:VALUE, got '" + std::string(text) + "'"
                  : "expected T (seconds), got '" + std::string(text) + "'");
  }
  const auto t = ParseDouble(text.substr(0, colon));
  if (!t || *t < 0)
    return InvalidArgumentError("bad time in '" + std::string(text) + "'");
  ScriptedEvent e;
  e.kind = kind;
  e.at_ms = SecondsToMs(*t);
  if (kind == ScriptedEvent::Kind::kSay) {
    const auto id = ParseDouble(text.substr(colon + 1));
    if (!id || *id != std::floor(*id) || *id < 0 || *id > 69) {
      return InvalidArgumentError("voice id must be 0..69 in '" + std::string(text) +
                                  "'");
    }
    e.voice_id = static_cast<int>(*id);
  } else if (kind == ScriptedEvent::Kind::kPlaceBall) {
    AIBO_ASSIGN_OR_RETURN(e.ball, ParsePoint(text.substr(colon + 1)));
  }
  return e;
}

Status LoadTomlConfig(const std::string& path, SimConfig* config) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFoundError("config file not found: " + path);
  }
  try {
    const toml::table root = toml::parse_file(path);
    return ApplyTable(root, config).WithContext(path);
  } catch (const toml::parse_error& e) {
    return InvalidArgumentError(path + ": " + std::string(e.description()));
  }
}

}  // namespace aibo::sim
