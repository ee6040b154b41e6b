#include "storage/config_codec.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <utility>
#include <vector>

namespace aibo::storage {
namespace {

using learning::Discretizer;
using learning::LearnerConfig;

constexpr std::string_view kFormat = "aibo-learner-config/1";

std::string D(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string F(float v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
  return buf;
}

std::string EncodeDiscretizer(const Discretizer& d) {
  std::string out;
  switch (d.kind()) {
    case Discretizer::Kind::kEqualWidth:
      return "equal_width " + D(d.min()) + " " + D(d.max()) + " " +
             std::to_string(d.radix());
    case Discretizer::Kind::kLogarithmic:
      return "logarithmic " + D(d.min()) + " " + D(d.max()) + " " +
             std::to_string(d.radix());
    case Discretizer::Kind::kEdges:
    case Discretizer::Kind::kQuantile:
      out = "edges " + D(d.min()) + " " + D(d.max());
      for (double e : d.edges()) out += " " + D(e);
      return out;
    case Discretizer::Kind::kValueMap:
      out = "value_map " + std::to_string(d.default_class()) + " " +
            std::to_string(d.radix());
      for (const auto& [value, cls] : d.value_map()) {
        out += " " + std::to_string(value) + ":" + std::to_string(cls);
      }
      return out;
    case Discretizer::Kind::kInteger:
      return "integer " + D(d.min()) + " " + D(d.max());
  }
  return "unknown";
}

std::vector<std::pair<std::string, std::string>> Fields(const LearnerConfig& c) {
  std::vector<std::pair<std::string, std::string>> f;
  f.emplace_back("format", std::string(kFormat));
  f.emplace_back("kind", c.kind == learning::LearnerKind::kTd ? "td" : "preference");
  std::string actions;
  for (learning::ActionId a : c.actions.actions()) {
    if (!actions.empty()) actions += ",";
    actions += learning::ActionName(a);
  }
  f.emplace_back("actions", actions);
  f.emplace_back("sensors", std::to_string(c.sensors.size()));
  for (size_t i = 0; i < c.sensors.size(); ++i) {
    const std::string p = "sensor." + std::to_string(i) + ".";
    const learning::SensorSpec& s = c.sensors[i];
    f.emplace_back(p + "name", s.name);
    f.emplace_back(p + "discretizer", EncodeDiscretizer(s.discretizer));
    f.emplace_back(p + "mask", s.mask ? s.mask->gate + " " +
                                            std::to_string(s.mask->gate_bin) + " " +
                                            std::to_string(s.mask->preset_bin)
                                      : "none");
  }
  f.emplace_back("memory_length", std::to_string(c.memory_length));
  f.emplace_back("td.algorithm", std::string(learning::AlgorithmName(c.td.algorithm)));
  f.emplace_back("td.alpha", D(c.td.alpha));
  f.emplace_back("td.gamma", D(c.td.gamma));
  f.emplace_back("td.lambda", D(c.td.lambda));
  f.emplace_back("td.traces.kind", c.td.traces.kind == learning::TraceKind::kReplacing
                                       ? "replacing"
                                       : "accumulating");
  f.emplace_back("td.traces.threshold", F(c.td.traces.threshold));
  f.emplace_back("td.traces.cap", std::to_string(c.td.traces.cap));
  f.emplace_back("td.instant_replays", std::to_string(c.td.instant_replays));
  f.emplace_back("td.initial_q", F(c.td.initial_q));
  f.emplace_back("policy.kind", std::string(learning::PolicyKindName(c.policy.kind)));
  f.emplace_back("policy.beta", D(c.policy.beta));
  f.emplace_back("policy.epsilon", D(c.policy.epsilon));
  f.emplace_back("reward.remote_control_reward", D(c.reward.remote_control_reward));
  f.emplace_back("reward.positive_reward", D(c.reward.positive_reward));
  f.emplace_back("reward.negative_reward", D(c.reward.negative_reward));
  f.emplace_back("reward.final_key", c.reward.final_key == learning::FinalKey::kState
                                         ? "state"
                                         : "transition");
  f.emplace_back("reward.resolve_by_evidence", c.reward.resolve_by_evidence ? "1" : "0");
  // Written only when on, so configs stored before the option existed read the same.
  if (c.reward.skip_revisited_finals) f.emplace_back("reward.skip_revisited_finals", "1");
  if (c.reward.rc_key == learning::FinalKey::kTransition)
    f.emplace_back("reward.rc_key", "transition");
  if (c.reward.final_value == learning::FinalValue::kMean) {
    f.emplace_back("reward.final_value", "mean");
    f.emplace_back("reward.final_prior", D(c.reward.final_prior));
  }
  // Written only when not the thesis's, likewise.
  if (c.reward.confirm_finals != 0) {
    f.emplace_back("reward.confirm_finals", std::to_string(c.reward.confirm_finals));
  }
  if (!c.reward.finals_judge_commands)
    f.emplace_back("reward.finals_judge_commands", "0");
  if (c.untried_below_taught) f.emplace_back("untried_below_taught", "1");
  if (c.reward.count_passages) f.emplace_back("reward.count_passages", "1");
  if (c.reward.weigh_by_consistency) f.emplace_back("reward.weigh_by_consistency", "1");
  if (c.feedback_delay.on()) {
    f.emplace_back("feedback_delay.min_ms", std::to_string(c.feedback_delay.min_ms));
    f.emplace_back("feedback_delay.max_ms", std::to_string(c.feedback_delay.max_ms));
  }
  f.emplace_back("preference.step", D(c.preference.step));
  // Written only when on; as sensor indices, in the order given.
  if (!c.fill_unvisited.empty()) {
    std::string indices;
    for (const std::string& name : c.fill_unvisited) {
      size_t i = 0;
      while (i < c.sensors.size() && c.sensors[i].name != name) ++i;
      indices += (indices.empty() ? "" : " ") + std::to_string(i);
    }
    f.emplace_back("fill_unvisited", indices);
  }
  return f;
}

std::vector<std::pair<std::string, std::string>> SplitLines(std::string_view text) {
  std::vector<std::pair<std::string, std::string>> out;
  while (!text.empty()) {
    size_t nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
    if (line.empty()) continue;
    size_t eq = line.find('=');
    if (eq == std::string_view::npos) {
      out.emplace_back(std::string(line), "");
    } else {
      out.emplace_back(std::string(line.substr(0, eq)), std::string(line.substr(eq + 1)));
    }
  }
  return out;
}

std::vector<std::string> Words(const std::string& s) {
  std::vector<std::string> w;
  std::istringstream in(s);
  std::string x;
  while (in >> x) w.push_back(x);
  return w;
}

Status Bad(const std::string& key, const std::string& value) {
  return InvalidArgumentError("config line '" + key + "=" + value + "' is not valid");
}

bool ToDouble(const std::string& s, double* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

bool ToInt(const std::string& s, int* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  long v = std::strtol(s.c_str(), &end, 10);
  *out = static_cast<int>(v);
  return end == s.c_str() + s.size();
}

StatusOr<Discretizer> ParseDiscretizer(const std::string& key, const std::string& value) {
  std::vector<std::string> w = Words(value);
  if (w.empty()) return Bad(key, value);
  double lo = 0, hi = 0;
  int n = 0;
  if (w[0] == "equal_width" || w[0] == "logarithmic") {
    if (w.size() != 4 || !ToDouble(w[1], &lo) || !ToDouble(w[2], &hi) ||
        !ToInt(w[3], &n)) {
      return Bad(key, value);
    }
    return w[0] == "equal_width" ? Discretizer::EqualWidth(lo, hi, n)
                                 : Discretizer::Logarithmic(lo, hi, n);
  }
  if (w[0] == "edges") {
    if (w.size() < 3 || !ToDouble(w[1], &lo) || !ToDouble(w[2], &hi))
      return Bad(key, value);
    std::vector<double> edges(w.size() - 3);
    for (size_t i = 3; i < w.size(); ++i) {
      if (!ToDouble(w[i], &edges[i - 3])) return Bad(key, value);
    }
    return Discretizer::Edges(lo, hi, std::move(edges));
  }
  if (w[0] == "integer") {
    if (w.size() != 3 || !ToDouble(w[1], &lo) || !ToDouble(w[2], &hi))
      return Bad(key, value);
    return Discretizer::Integer(static_cast<int>(lo), static_cast<int>(hi));
  }
  if (w[0] == "value_map") {
    int def = 0, classes = 0;
    if (w.size() < 3 || !ToInt(w[1], &def) || !ToInt(w[2], &classes))
      return Bad(key, value);
    std::vector<std::pair<int, int>> map;
    for (size_t i = 3; i < w.size(); ++i) {
      size_t colon = w[i].find(':');
      int v = 0, c = 0;
      if (colon == std::string::npos || !ToInt(w[i].substr(0, colon), &v) ||
          !ToInt(w[i].substr(colon + 1), &c)) {
        return Bad(key, value);
      }
      map.emplace_back(v, c);
    }
    return Discretizer::ValueMap(std::move(map), def, classes);
  }
  return Bad(key, value);
}

}  // namespace

std::string EncodeConfig(const LearnerConfig& config) {
  std::string out;
  for (const auto& [k, v] : Fields(config)) out += k + "=" + v + "\n";
  return out;
}

uint64_t ConfigTextHash(std::string_view text) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

uint64_t ConfigHash(const LearnerConfig& config) {
  return ConfigTextHash(EncodeConfig(config));
}

StatusOr<LearnerConfig> ParseConfig(std::string_view text) {
  std::map<std::string, std::string> kv;
  for (auto& [k, v] : SplitLines(text)) kv[k] = v;
  auto get = [&](const std::string& key) -> StatusOr<std::string> {
    auto it = kv.find(key);
    if (it == kv.end()) return InvalidArgumentError("config has no '" + key + "' line");
    return it->second;
  };
  auto get_double = [&](const std::string& key, double* out) -> Status {
    AIBO_ASSIGN_OR_RETURN(std::string v, get(key));
    return ToDouble(v, out) ? Status::Ok() : Bad(key, v);
  };
  auto get_int = [&](const std::string& key, int* out) -> Status {
    AIBO_ASSIGN_OR_RETURN(std::string v, get(key));
    return ToInt(v, out) ? Status::Ok() : Bad(key, v);
  };

  AIBO_ASSIGN_OR_RETURN(std::string format, get("format"));
  if (format != kFormat) {
    return InvalidArgumentError("config format '" + format + "' is not " +
                                std::string(kFormat));
  }
  LearnerConfig c;
  AIBO_ASSIGN_OR_RETURN(std::string kind, get("kind"));
  if (kind == "td") {
    c.kind = learning::LearnerKind::kTd;
  } else if (kind == "preference") {
    c.kind = learning::LearnerKind::kPreference;
  } else {
    return Bad("kind", kind);
  }
  AIBO_ASSIGN_OR_RETURN(std::string actions, get("actions"));
  std::vector<std::string> names;
  for (size_t start = 0; start <= actions.size();) {
    size_t comma = actions.find(',', start);
    if (comma == std::string::npos) comma = actions.size();
    names.push_back(actions.substr(start, comma - start));
    start = comma + 1;
  }
  auto set = learning::ActionSet::FromNames(names);
  if (!set.ok()) return set.status().WithContext("config line 'actions'");
  c.actions = *set;

  int sensors = 0;
  AIBO_RETURN_IF_ERROR(get_int("sensors", &sensors));
  for (int i = 0; i < sensors; ++i) {
    const std::string p = "sensor." + std::to_string(i) + ".";
    learning::SensorSpec s{
        .name = "", .discretizer = *Discretizer::Integer(0, 0), .mask = {}};
    AIBO_ASSIGN_OR_RETURN(s.name, get(p + "name"));
    AIBO_ASSIGN_OR_RETURN(std::string disc, get(p + "discretizer"));
    auto d = ParseDiscretizer(p + "discretizer", disc);
    if (!d.ok()) return d.status().WithContext("config line '" + p + "discretizer'");
    s.discretizer = *d;
    AIBO_ASSIGN_OR_RETURN(std::string mask, get(p + "mask"));
    if (mask != "none") {
      std::vector<std::string> w = Words(mask);
      learning::SensorMask m;
      if (w.size() != 3 || !ToInt(w[1], &m.gate_bin) || !ToInt(w[2], &m.preset_bin)) {
        return Bad(p + "mask", mask);
      }
      m.gate = w[0];
      s.mask = m;
    }
    c.sensors.push_back(std::move(s));
  }
  AIBO_RETURN_IF_ERROR(get_int("memory_length", &c.memory_length));
  AIBO_ASSIGN_OR_RETURN(std::string algorithm, get("td.algorithm"));
  AIBO_ASSIGN_OR_RETURN(c.td.algorithm, learning::AlgorithmFromName(algorithm));
  AIBO_RETURN_IF_ERROR(get_double("td.alpha", &c.td.alpha));
  AIBO_RETURN_IF_ERROR(get_double("td.gamma", &c.td.gamma));
  AIBO_RETURN_IF_ERROR(get_double("td.lambda", &c.td.lambda));
  AIBO_ASSIGN_OR_RETURN(std::string traces, get("td.traces.kind"));
  if (traces == "replacing") {
    c.td.traces.kind = learning::TraceKind::kReplacing;
  } else if (traces == "accumulating") {
    c.td.traces.kind = learning::TraceKind::kAccumulating;
  } else {
    return Bad("td.traces.kind", traces);
  }
  double d = 0;
  AIBO_RETURN_IF_ERROR(get_double("td.traces.threshold", &d));
  c.td.traces.threshold = static_cast<float>(d);
  AIBO_RETURN_IF_ERROR(get_int("td.traces.cap", &c.td.traces.cap));
  AIBO_RETURN_IF_ERROR(get_int("td.instant_replays", &c.td.instant_replays));
  AIBO_RETURN_IF_ERROR(get_double("td.initial_q", &d));
  c.td.initial_q = static_cast<float>(d);
  AIBO_ASSIGN_OR_RETURN(std::string policy, get("policy.kind"));
  AIBO_ASSIGN_OR_RETURN(c.policy.kind, learning::PolicyKindFromName(policy));
  AIBO_RETURN_IF_ERROR(get_double("policy.beta", &c.policy.beta));
  AIBO_RETURN_IF_ERROR(get_double("policy.epsilon", &c.policy.epsilon));
  AIBO_RETURN_IF_ERROR(
      get_double("reward.remote_control_reward", &c.reward.remote_control_reward));
  AIBO_RETURN_IF_ERROR(get_double("reward.positive_reward", &c.reward.positive_reward));
  AIBO_RETURN_IF_ERROR(get_double("reward.negative_reward", &c.reward.negative_reward));
  AIBO_ASSIGN_OR_RETURN(std::string final_key, get("reward.final_key"));
  if (final_key != "state" && final_key != "transition") {
    return Bad("reward.final_key", final_key);
  }
  c.reward.final_key =
      final_key == "state" ? learning::FinalKey::kState : learning::FinalKey::kTransition;
  AIBO_ASSIGN_OR_RETURN(std::string resolve, get("reward.resolve_by_evidence"));
  c.reward.resolve_by_evidence = resolve == "1";
  if (auto it = kv.find("reward.skip_revisited_finals"); it != kv.end()) {
    if (it->second != "1") return Bad("reward.skip_revisited_finals", it->second);
    c.reward.skip_revisited_finals = true;
  }
  if (auto it = kv.find("reward.rc_key"); it != kv.end()) {
    if (it->second != "transition") return Bad("reward.rc_key", it->second);
    c.reward.rc_key = learning::FinalKey::kTransition;
  }
  if (auto it = kv.find("reward.final_value"); it != kv.end()) {
    if (it->second != "mean") return Bad("reward.final_value", it->second);
    c.reward.final_value = learning::FinalValue::kMean;
    AIBO_RETURN_IF_ERROR(get_double("reward.final_prior", &c.reward.final_prior));
  }
  if (kv.count("reward.confirm_finals") != 0) {
    AIBO_RETURN_IF_ERROR(get_int("reward.confirm_finals", &c.reward.confirm_finals));
  }
  if (auto it = kv.find("reward.finals_judge_commands"); it != kv.end()) {
    if (it->second != "0") return Bad("reward.finals_judge_commands", it->second);
    c.reward.finals_judge_commands = false;
  }
  if (auto it = kv.find("reward.count_passages"); it != kv.end()) {
    if (it->second != "1") return Bad("reward.count_passages", it->second);
    c.reward.count_passages = true;
  }
  if (auto it = kv.find("reward.weigh_by_consistency"); it != kv.end()) {
    if (it->second != "1") return Bad("reward.weigh_by_consistency", it->second);
    c.reward.weigh_by_consistency = true;
  }
  if (kv.count("feedback_delay.max_ms") != 0) {
    AIBO_RETURN_IF_ERROR(get_int("feedback_delay.min_ms", &c.feedback_delay.min_ms));
    AIBO_RETURN_IF_ERROR(get_int("feedback_delay.max_ms", &c.feedback_delay.max_ms));
  }
  if (auto it = kv.find("untried_below_taught"); it != kv.end()) {
    if (it->second != "1") return Bad("untried_below_taught", it->second);
    c.untried_below_taught = true;
  }
  AIBO_RETURN_IF_ERROR(get_double("preference.step", &c.preference.step));
  if (auto it = kv.find("fill_unvisited"); it != kv.end()) {
    const std::vector<std::string> w = Words(it->second);
    if (w.empty()) return Bad("fill_unvisited", it->second);
    for (const std::string& index : w) {
      int i = -1;
      if (!ToInt(index, &i) || i < 0 || i >= static_cast<int>(c.sensors.size())) {
        return Bad("fill_unvisited", it->second);
      }
      c.fill_unvisited.push_back(c.sensors[i].name);
    }
  }
  return c;
}

ConfigDiff DiffConfigs(std::string_view stored_text, std::string_view new_text) {
  auto a = SplitLines(stored_text);
  auto b = SplitLines(new_text);
  std::map<std::string, std::string> bm(b.begin(), b.end());
  std::map<std::string, std::string> am(a.begin(), a.end());
  auto blocking = [](const std::string& key) {
    if (key == "format" || key == "actions" || key == "sensors") return true;
    return key.starts_with("sensor.") && key.ends_with(".name");
  };
  auto describe = [&](const std::string& key, const std::string& x,
                      const std::string& y) {
    if (key == "actions") {
      auto count = [](const std::string& s) {
        return s.empty() ? 0 : 1 + static_cast<int>(std::count(s.begin(), s.end(), ','));
      };
      return "actions differ: stored config enables " + std::to_string(count(x)) +
             " actions (" + x + "), new config " + std::to_string(count(y)) + " (" + y +
             ")";
    }
    return key + " differs: stored config has '" + x + "', new config '" + y + "'";
  };

  ConfigDiff diff;
  // Walk the union of keys in the stored order, then keys only the new text has.
  std::vector<std::string> keys;
  for (const auto& [k, v] : a) keys.push_back(k);
  for (const auto& [k, v] : b) {
    if (!am.count(k)) keys.push_back(k);
  }
  for (const std::string& k : keys) {
    const std::string x = am.count(k) ? am[k] : "(absent)";
    const std::string y = bm.count(k) ? bm[k] : "(absent)";
    if (x == y) continue;
    if (diff.equal) {
      diff.equal = false;
      diff.field = k;
      diff.message = describe(k, x, y);
    }
    if (blocking(k)) {
      diff.rederivable = false;
      diff.field = k;
      diff.message = describe(k, x, y);
      break;
    }
  }
  return diff;
}

}  // namespace aibo::storage
