#include "rcode_bridge/action_map.h"

#include <toml++/toml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "rcode_bridge/rcode_reader.h"

namespace aibo::rcode {

namespace {

constexpr int kMaxVoiceId = 69;

bool IsVariableName(std::string_view name) {
  if (name.empty()) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
           c == '_';
  });
}

Status KeyError(std::string_view source, std::string_view key, std::string_view what) {
  return InvalidArgumentError(std::string(source) + ": " + std::string(key) + ": " +
                              std::string(what));
}

Status ReadTouchList(const toml::table& feedback, std::string_view source,
                     std::string_view key, std::vector<std::string>* out) {
  const std::string full = "feedback." + std::string(key);
  const toml::node* node = feedback.get(key);
  if (node == nullptr) return Status::Ok();
  const toml::array* array = node->as_array();
  if (array == nullptr)
    return KeyError(source, full, "must be an array of variable names");
  for (const toml::node& item : *array) {
    const std::optional<std::string> name = item.value<std::string>();
    if (!item.is_string() || !name) {
      return KeyError(source, full, "must be an array of variable names");
    }
    if (!IsVariableName(*name)) {
      return KeyError(source, full,
                      "'" + EscapeForLog(*name) + "' is not a variable name");
    }
    out->push_back(*name);
  }
  return Status::Ok();
}

Status ReadVoiceList(const toml::table& feedback, std::string_view source,
                     std::string_view key, std::vector<int>* out) {
  const std::string full = "feedback." + std::string(key);
  const toml::node* node = feedback.get(key);
  if (node == nullptr) return Status::Ok();
  const toml::array* array = node->as_array();
  if (array == nullptr) return KeyError(source, full, "must be an array of voice ids");
  for (const toml::node& item : *array) {
    if (!item.is_integer())
      return KeyError(source, full, "must be an array of voice ids");
    const int64_t id = item.value<int64_t>().value_or(-1);
    if (id < 0 || id > kMaxVoiceId) {
      return KeyError(source, full,
                      "voice id " + std::to_string(id) + " is outside 0..69");
    }
    out->push_back(static_cast<int>(id));
  }
  return Status::Ok();
}

template <typename T>
bool Overlaps(const std::vector<T>& a, const std::vector<T>& b, T* common) {
  for (const T& x : a) {
    if (std::find(b.begin(), b.end(), x) != b.end()) {
      *common = x;
      return true;
    }
  }
  return false;
}

}  // namespace

Feedback ActionMap::FeedbackFor(const TouchEvent& e) const {
  if (std::find(praise_touch_.begin(), praise_touch_.end(), e.sensor) !=
      praise_touch_.end())
    return Feedback::kPraise;
  if (std::find(scold_touch_.begin(), scold_touch_.end(), e.sensor) != scold_touch_.end())
    return Feedback::kScold;
  return Feedback::kNone;
}

Feedback ActionMap::FeedbackFor(const VoiceEvent& e) const {
  if (std::find(praise_voice_.begin(), praise_voice_.end(), e.voice_id) !=
      praise_voice_.end())
    return Feedback::kPraise;
  if (std::find(scold_voice_.begin(), scold_voice_.end(), e.voice_id) !=
      scold_voice_.end())
    return Feedback::kScold;
  return Feedback::kNone;
}

std::vector<std::string> ActionMap::TouchSensors() const {
  std::vector<std::string> out = praise_touch_;
  out.insert(out.end(), scold_touch_.begin(), scold_touch_.end());
  return out;
}

StatusOr<ActionMap> ParseActionMap(std::string_view toml_text, std::string_view source) {
  toml::table root;
  try {
    root = toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    return InvalidArgumentError(std::string(source) + ":" + std::to_string(where.line) +
                                ":" + std::to_string(where.column) + ": " +
                                std::string(e.description()));
  }

  ActionMap map;
  for (const auto& [key, node] : root) {
    if (key.str() != "actions" && key.str() != "feedback") {
      return KeyError(source, key.str(),
                      "unknown section (expected [actions] and [feedback])");
    }
  }
  const toml::table* actions = root["actions"].as_table();
  if (actions == nullptr) return KeyError(source, "actions", "missing [actions] table");
  std::array<bool, learning::kNumActions> seen{};
  for (const auto& [key, node] : *actions) {
    const std::string full = "actions." + std::string(key.str());
    const StatusOr<learning::ActionId> id = learning::ActionFromName(key.str());
    if (!id.ok()) {
      return KeyError(source, full, "unknown action '" + std::string(key.str()) + "'");
    }
    const std::optional<std::string> command = node.value<std::string>();
    if (!node.is_string() || !command) {
      return KeyError(source, full,
                      "must be a string (an R-CODE statement, or \"\" for none)");
    }
    const size_t index = static_cast<size_t>(*id);
    seen[index] = true;
    if (command->empty()) continue;
    const StatusOr<std::string> line = BuildCommandLine(*command);
    if (!line.ok()) return KeyError(source, full, line.status().message());
    const char c = (*command)[0];
    if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'))) {
      return KeyError(source, full, "'" + *command + "' is not an R-CODE statement");
    }
    map.commands_[index] = *command;
  }
  for (const learning::ActionInfo& info : learning::ActionCatalogue()) {
    if (!seen[static_cast<size_t>(info.id)]) {
      return KeyError(source, "actions." + std::string(info.name),
                      "missing (every action needs a command; \"\" sends nothing)");
    }
  }

  if (const toml::node* fb = root.get("feedback")) {
    const toml::table* feedback = fb->as_table();
    if (feedback == nullptr) return KeyError(source, "feedback", "must be a table");
    for (const auto& [key, node] : *feedback) {
      const std::string_view k = key.str();
      if (k != "praise_touch" && k != "scold_touch" && k != "praise_voice" &&
          k != "scold_voice") {
        return KeyError(source, "feedback." + std::string(k), "unknown key");
      }
    }
    AIBO_RETURN_IF_ERROR(
        ReadTouchList(*feedback, source, "praise_touch", &map.praise_touch_));
    AIBO_RETURN_IF_ERROR(
        ReadTouchList(*feedback, source, "scold_touch", &map.scold_touch_));
    AIBO_RETURN_IF_ERROR(
        ReadVoiceList(*feedback, source, "praise_voice", &map.praise_voice_));
    AIBO_RETURN_IF_ERROR(
        ReadVoiceList(*feedback, source, "scold_voice", &map.scold_voice_));
    std::string touch;
    if (Overlaps(map.praise_touch_, map.scold_touch_, &touch)) {
      return KeyError(source, "feedback",
                      "touch '" + touch + "' is both praise and scold");
    }
    int voice = 0;
    if (Overlaps(map.praise_voice_, map.scold_voice_, &voice)) {
      return KeyError(source, "feedback",
                      "voice id " + std::to_string(voice) + " is both praise and scold");
    }
  }
  return map;
}

StatusOr<ActionMap> LoadActionMap(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFoundError("action map not found: " + path);
  }
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open()) return NotFoundError("cannot read action map: " + path);
  std::stringstream text;
  text << in.rdbuf();
  return ParseActionMap(text.str(), path);
}

}  // namespace aibo::rcode
