#include "rcode_bridge/bridge_config.h"

#include <toml++/toml.h>

#include <charconv>
#include <cmath>
#include <filesystem>

#include "common/quote.h"
#include "common/toml_keys.h"

namespace aibo::rcode {
namespace {

namespace fs = std::filesystem;

Status ValueError(const toml::node& node, std::string_view key, std::string_view what) {
  return InvalidArgumentError("line " + std::to_string(node.source().begin.line) + ": '" +
                              std::string(key) + "' " + std::string(what));
}

// A path value, made absolute against the file's directory, so a unit's
// working directory does not matter.
std::string Resolve(const std::string& file, const std::string& value) {
  if (value.empty() || fs::path(value).is_absolute()) return value;
  return (fs::absolute(file).parent_path() / value).lexically_normal().string();
}

Status ReadString(const toml::table& t, std::string_view key, std::string_view name,
                  std::string* out) {
  const toml::node* node = t.get(key);
  if (node == nullptr) return Status::Ok();
  if (!node->is_string()) return ValueError(*node, name, "must be a string");
  *out = node->as_string()->get();
  return Status::Ok();
}

// As ReadString, for a path: made absolute against the file's directory.
Status ReadPath(const std::string& file, const toml::table& t, std::string_view key,
                std::string_view name, std::string* out) {
  if (t.get(key) == nullptr) return Status::Ok();
  AIBO_RETURN_IF_ERROR(ReadString(t, key, name, out));
  *out = Resolve(file, *out);
  return Status::Ok();
}

Status ReadPositiveInteger(const toml::table& t, std::string_view key, int64_t* out) {
  const toml::node* node = t.get(key);
  if (node == nullptr) return Status::Ok();
  const std::optional<int64_t> v = node->value_exact<int64_t>();
  if (!v || *v < 1 || *v > 86'400'000) {
    return ValueError(*node, key, "must be an integer 1..86400000");
  }
  *out = *v;
  return Status::Ok();
}

Status Apply(const std::string& path, const toml::table& root, BridgeSettings* s) {
  AIBO_RETURN_IF_ERROR(CheckKnownKeys(
      root, "",
      {"robot", "actions", "frame_rate", "action_timeout_ms", "wait_poll_ms", "aibod"}));
  if (const toml::node* robot = root.get("robot")) {
    AIBO_RETURN_IF_ERROR(ReadString(root, "robot", "robot", &s->robot));
    std::string host;
    uint16_t port = 0;
    const Status parsed = ParseHostPort(s->robot, &host, &port);
    if (!parsed.ok()) return ValueError(*robot, "robot", parsed.message());
  }
  AIBO_RETURN_IF_ERROR(ReadPath(path, root, "actions", "actions", &s->actions));
  if (const toml::node* rate = root.get("frame_rate")) {
    const std::optional<double> v = rate->value<double>();
    if (!v || !std::isfinite(*v) || *v <= 0 || *v > 1000) {
      return ValueError(*rate, "frame_rate", "must be a number in (0, 1000]");
    }
    s->frame_rate = *v;
  }
  AIBO_RETURN_IF_ERROR(
      ReadPositiveInteger(root, "action_timeout_ms", &s->action_timeout_ms));
  AIBO_RETURN_IF_ERROR(ReadPositiveInteger(root, "wait_poll_ms", &s->wait_poll_ms));

  AIBO_ASSIGN_OR_RETURN(
      const toml::table* a,
      KnownSection(root, "aibod",
                   {"addr", "context", "tls", "ca_file", "cert", "key", "token_file"}));
  if (a == nullptr) return Status::Ok();
  clients::ConnectionFlags& c = s->aibod;
  AIBO_RETURN_IF_ERROR(ReadString(*a, "addr", "aibod.addr", &c.addr));
  AIBO_RETURN_IF_ERROR(ReadString(*a, "context", "aibod.context", &c.context));
  if (const toml::node* tls = a->get("tls")) {
    if (!tls->is_boolean()) return ValueError(*tls, "aibod.tls", "must be true or false");
    c.tls = tls->as_boolean()->get();
  }
  for (const auto& [key, field] :
       {std::pair{"ca_file", &c.ca_file}, std::pair{"cert", &c.cert},
        std::pair{"key", &c.key}, std::pair{"token_file", &c.token_file}}) {
    AIBO_RETURN_IF_ERROR(ReadPath(path, *a, key, std::string("aibod.") + key, field));
  }
  return Status::Ok();
}

}  // namespace

Status ParseHostPort(std::string_view text, std::string* host, uint16_t* port) {
  const size_t colon = text.rfind(':');
  unsigned value = 0;
  bool ok = colon != std::string_view::npos && colon != 0;
  if (ok) {
    const char* end = text.data() + text.size();
    const auto [p, ec] = std::from_chars(text.data() + colon + 1, end, value);
    ok = ec == std::errc() && p == end && value <= 65535;
  }
  if (!ok) {
    return InvalidArgumentError("expected HOST:PORT, got '" + QuoteForError(text) + "'");
  }
  *host = std::string(text.substr(0, colon));
  *port = static_cast<uint16_t>(value);
  return Status::Ok();
}

Status LoadBridgeConfig(const std::string& path, BridgeSettings* settings) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    return NotFoundError("config file not found: " + path);
  }
  BridgeSettings s = *settings;
  try {
    const toml::table root = toml::parse_file(path);
    AIBO_RETURN_IF_ERROR(Apply(path, root, &s).WithContext(path));
  } catch (const toml::parse_error& e) {
    return InvalidArgumentError(path + ": line " + std::to_string(e.source().begin.line) +
                                ": " + std::string(e.description()));
  }
  *settings = std::move(s);
  return Status::Ok();
}

clients::ConnectionFlags OverrideConnection(const clients::ConnectionFlags& file,
                                            const clients::ConnectionFlags& flags) {
  clients::ConnectionFlags out = file;
  for (const auto& [from, to] :
       {std::pair{&flags.addr, &out.addr}, std::pair{&flags.context, &out.context},
        std::pair{&flags.ca_file, &out.ca_file}, std::pair{&flags.cert, &out.cert},
        std::pair{&flags.key, &out.key}, std::pair{&flags.token_file, &out.token_file}}) {
    if (!from->empty()) *to = *from;
  }
  out.tls = file.tls || flags.tls;
  return out;
}

}  // namespace aibo::rcode
