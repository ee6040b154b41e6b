#include "server/daemon_config.h"

#include <toml++/toml.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <span>
#include <sstream>
#include <utility>

#include "common/quote.h"
#include "common/toml_keys.h"
#include "server/security.h"

namespace aibo::server {
namespace {

using learning::Discretizer;

// The [limits] keys with their ranges: one list parses, checks, prints and
// compares them, so a key added here is handled everywhere.
struct LimitField {
  const char* name;
  int LimitsConfig::*field;
  int min;
  int max;
};
constexpr LimitField kLimitFields[] = {
    {"stream_queue_messages", &LimitsConfig::stream_queue_messages, 1, 1 << 20},
    {"stream_queue_bytes", &LimitsConfig::stream_queue_bytes, 1024, 1 << 30},
    {"event_queue_bytes", &LimitsConfig::event_queue_bytes, 1024, 1 << 30},
    {"max_frame_bytes", &LimitsConfig::max_frame_bytes, 256, 64 << 20},
    {"max_streams_per_peer", &LimitsConfig::max_streams_per_peer, 1, 1 << 20},
    {"max_streams", &LimitsConfig::max_streams, 1, 1 << 20},
    {"keepalive_time_ms", &LimitsConfig::keepalive_time_ms, 100, 3600000},
    {"keepalive_timeout_ms", &LimitsConfig::keepalive_timeout_ms, 100, 3600000},
    {"max_connection_idle_ms", &LimitsConfig::max_connection_idle_ms, 1000, 86400000},
    {"handshake_timeout_ms", &LimitsConfig::handshake_timeout_ms, 100, 3600000},
    {"descriptor_reserve", &LimitsConfig::descriptor_reserve, 0, 1 << 16},
    {"store_reader_threads", &LimitsConfig::store_reader_threads, 2, 64},
    {"store_reader_queue", &LimitsConfig::store_reader_queue, 1, 1 << 16},
};

// The keys each table of aibod.toml may hold (the [limits] ones are
// kLimitFields'); any other is refused, since a misspelt key would otherwise
// leave its default in force unseen.
constexpr std::string_view kRootKeys[] = {"listen",
                                          "local_socket",
                                          "local_socket_mode",
                                          "local_socket_group",
                                          "local_role",
                                          "port_file",
                                          "state_dir",
                                          "log_level",
                                          "mode",
                                          "metrics_listen",
                                          "metrics_public",
                                          "lease_timeout_ms",
                                          "action_timeout_ms",
                                          "event_queue",
                                          "max_message_bytes",
                                          "seed",
                                          "snapshot_every",
                                          "store_max_pages",
                                          "touch_feedback",
                                          "touch_debounce_ms",
                                          "ending_feedback_ms",
                                          "praise_voice_ids",
                                          "scold_voice_ids",
                                          "security",
                                          "limits",
                                          "learner",
                                          "dreaming"};
constexpr std::string_view kSecurityKeys[] = {"tls_cert", "tls_key", "tls_client_ca",
                                              "token_file"};
// [learner]'s keys besides the learning parameters (LearningParameterKeys).
constexpr std::string_view kLearnerTaskKeys[] = {
    "profile", "kind",           "memory_length",    "actions",
    "sensors", "fill_unvisited", "feedback_delay_ms"};
// One list for every kind of discretizer: a key another kind reads is not
// refused here.
constexpr std::string_view kSensorKeys[] = {"name",          "kind",    "min",     "max",
                                            "bins",          "edges",   "samples", "map",
                                            "default_class", "classes", "mask"};
constexpr std::string_view kMaskKeys[] = {"gate", "gate_bin", "preset_bin"};
constexpr std::string_view kDreamingKeys[] = {
    "max_passes",   "tolerance",    "rbf",          "rbf_width",        "fading_memory",
    "fading_decay", "fading_slots", "model_replay", "planning_updates", "threads"};

// [learner]'s keys: the task's and the learning parameters.
const std::vector<std::string_view>& LearnerKeys() {
  static const std::vector<std::string_view> keys = [] {
    std::vector<std::string_view> k(std::begin(kLearnerTaskKeys),
                                    std::end(kLearnerTaskKeys));
    const std::span<const std::string_view> learning = learning::LearningParameterKeys();
    k.insert(k.end(), learning.begin(), learning.end());
    return k;
  }();
  return keys;
}

const std::vector<std::string_view>& LimitKeys() {
  static const std::vector<std::string_view> keys = [] {
    std::vector<std::string_view> k;
    for (const LimitField& f : kLimitFields) k.push_back(f.name);
    return k;
  }();
  return keys;
}

template <typename T>
Status Get(const toml::table& t, std::string_view key, std::string_view path, T* out) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return Status::Ok();
  if constexpr (std::is_same_v<T, bool>) {
    if (auto v = n->value<bool>()) {
      *out = *v;
      return Status::Ok();
    }
  } else if constexpr (std::is_integral_v<T>) {
    if (auto v = n->value<int64_t>()) {
      // Refused rather than wrapped: 4294967306 is not 10.
      if (!std::in_range<T>(*v)) {
        return InvalidArgumentError(std::string(path) + std::string(key) + ": " +
                                    std::to_string(*v) + " is out of range");
      }
      *out = static_cast<T>(*v);
      return Status::Ok();
    }
  } else if constexpr (std::is_floating_point_v<T>) {
    if (auto v = n->value<double>()) {
      *out = static_cast<T>(*v);
      return Status::Ok();
    }
  } else {
    if (auto v = n->value<std::string>()) {
      *out = *v;
      return Status::Ok();
    }
  }
  return InvalidArgumentError(std::string(path) + std::string(key) + ": wrong type");
}

// A list of T under `key` (absent: *out unchanged); `what` names T in errors.
template <typename T, typename Read>
Status GetList(const toml::table& t, std::string_view key, std::string_view path,
               const char* what, std::vector<T>* out) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return Status::Ok();
  const toml::array* a = n->as_array();
  if (a == nullptr)
    return InvalidArgumentError(std::string(path) + std::string(key) + ": not a list");
  out->clear();
  for (const auto& e : *a) {
    auto v = e.template value<Read>();
    if (!v)
      return InvalidArgumentError(std::string(path) + std::string(key) + ": not " + what);
    out->push_back(static_cast<T>(*v));
  }
  return Status::Ok();
}

Status GetIntList(const toml::table& t, std::string_view key, std::string_view path,
                  std::vector<int>* out) {
  return GetList<int, int64_t>(t, key, path, "integers", out);
}

Status GetDoubleList(const toml::table& t, std::string_view key, std::string_view path,
                     std::vector<double>* out) {
  return GetList<double, double>(t, key, path, "numbers", out);
}

StatusOr<learning::SensorSpec> ParseSensor(const toml::table& t,
                                           const std::string& path) {
  std::string name;
  std::string kind = "equal_width";
  double min = 0, max = 1;
  int bins = 1, default_class = 0, classes = 2;
  std::vector<double> edges, samples;
  AIBO_RETURN_IF_ERROR(CheckKnownKeys(t, path.substr(0, path.size() - 1), kSensorKeys));
  AIBO_RETURN_IF_ERROR(Get(t, "name", path, &name));
  if (name.empty()) return InvalidArgumentError(path + "name: required");
  AIBO_RETURN_IF_ERROR(Get(t, "kind", path, &kind));
  AIBO_RETURN_IF_ERROR(Get(t, "min", path, &min));
  AIBO_RETURN_IF_ERROR(Get(t, "max", path, &max));
  AIBO_RETURN_IF_ERROR(Get(t, "bins", path, &bins));
  AIBO_RETURN_IF_ERROR(Get(t, "default_class", path, &default_class));
  AIBO_RETURN_IF_ERROR(Get(t, "classes", path, &classes));
  AIBO_RETURN_IF_ERROR(GetDoubleList(t, "edges", path, &edges));
  AIBO_RETURN_IF_ERROR(GetDoubleList(t, "samples", path, &samples));
  StatusOr<Discretizer> d =
      InvalidArgumentError(path + "kind: unknown discretizer '" + kind +
                           "' (equal_width, edges, log, quantile, "
                           "value_map, integer)");
  if (kind == "equal_width") d = Discretizer::EqualWidth(min, max, bins);
  if (kind == "edges") d = Discretizer::Edges(min, max, edges);
  if (kind == "log") d = Discretizer::Logarithmic(min, max, bins);
  if (kind == "quantile") d = Discretizer::Quantile(samples, min, max, bins);
  if (kind == "integer") {
    d = Discretizer::Integer(static_cast<int>(min), static_cast<int>(max));
  }
  if (kind == "value_map") {
    std::vector<std::pair<int, int>> map;
    if (const toml::array* a = t.get_as<toml::array>("map")) {
      for (const auto& e : *a) {
        const toml::array* pair = e.as_array();
        if (pair == nullptr || pair->size() != 2 || !pair->get(0)->value<int64_t>() ||
            !pair->get(1)->value<int64_t>()) {
          return InvalidArgumentError(path + "map: expected [[value, class], ...]");
        }
        map.emplace_back(static_cast<int>(*pair->get(0)->value<int64_t>()),
                         static_cast<int>(*pair->get(1)->value<int64_t>()));
      }
    }
    d = Discretizer::ValueMap(std::move(map), default_class, classes);
  }
  if (!d.ok()) return d.status().WithContext(path.substr(0, path.size() - 1));
  learning::SensorSpec spec{name, *d, std::nullopt};
  if (const toml::table* m = t.get_as<toml::table>("mask")) {
    learning::SensorMask mask;
    AIBO_RETURN_IF_ERROR(CheckKnownKeys(*m, path + "mask", kMaskKeys));
    AIBO_RETURN_IF_ERROR(Get(*m, "gate", path + "mask.", &mask.gate));
    AIBO_RETURN_IF_ERROR(Get(*m, "gate_bin", path + "mask.", &mask.gate_bin));
    AIBO_RETURN_IF_ERROR(Get(*m, "preset_bin", path + "mask.", &mask.preset_bin));
    spec.mask = mask;
  }
  return spec;
}

// The [dreaming] keys that say what a dream does, which the recommended
// profile fixes; the passes, tolerance, planning budget and threads say how
// long it may take and stay the configuration's.
constexpr std::string_view kDreamProfileKeys[] = {
    "rbf", "rbf_width", "fading_memory", "fading_decay", "fading_slots", "model_replay"};

// INVALID_ARGUMENT naming the first key of `t` the profile fixes.
Status CheckProfile(const toml::table& t, learning::LearnerProfile profile) {
  for (const auto& [key, value] : t) {
    AIBO_RETURN_IF_ERROR(learning::FixedByProfile(profile, key.str()));
  }
  return Status::Ok();
}

Status CheckDreamProfile(const toml::table& t, learning::LearnerProfile profile) {
  if (profile != learning::LearnerProfile::kRecommended) return Status::Ok();
  for (std::string_view key : kDreamProfileKeys) {
    if (t.contains(key)) {
      return InvalidArgumentError(
          "dreaming." + std::string(key) +
          " is fixed by [learner] profile \"recommended\"; remove it, or set profile = "
          "\"custom\" to choose it");
    }
  }
  return Status::Ok();
}

// The learning parameters of profile "custom" before its keys are read: the
// learner's built-in defaults (the thesis's mechanisms) with 5.3's alpha,
// beta and r_rc - what aibod's [learner] meant before profiles existed.
void SetCustomDefaults(learning::LearnerConfig* c) {
  const learning::LearnerConfig built_in;
  c->td = built_in.td;
  c->policy = built_in.policy;
  c->reward = built_in.reward;
  c->fill_unvisited.clear();
  c->untried_below_taught = built_in.untried_below_taught;
  c->feedback_delay = built_in.feedback_delay;
  c->td.alpha = 0.3;
  c->policy.beta = 50;
  c->reward.remote_control_reward = 0.1;
}

Status ParseLearner(const toml::table& t, learning::LearnerConfig* c,
                    learning::LearnerProfile* profile) {
  const std::string p = "learner.";
  AIBO_RETURN_IF_ERROR(CheckKnownKeys(t, "learner", LearnerKeys()));
  std::string profile_name(learning::LearnerProfileName(*profile));
  AIBO_RETURN_IF_ERROR(Get(t, "profile", p, &profile_name));
  StatusOr<learning::LearnerProfile> named =
      learning::LearnerProfileFromName(profile_name);
  if (!named.ok()) return named.status().WithContext("learner.profile");
  *profile = *named;
  AIBO_RETURN_IF_ERROR(CheckProfile(t, *profile));
  if (*profile == learning::LearnerProfile::kCustom) SetCustomDefaults(c);
  std::string kind = c->kind == learning::LearnerKind::kTd ? "td" : "baseline";
  AIBO_RETURN_IF_ERROR(Get(t, "kind", p, &kind));
  if (kind == "td") {
    c->kind = learning::LearnerKind::kTd;
  } else if (kind == "baseline") {
    c->kind = learning::LearnerKind::kPreference;
  } else {
    return InvalidArgumentError("learner.kind: unknown '" + kind + "' (td or baseline)");
  }
  std::string algorithm(learning::AlgorithmName(c->td.algorithm));
  AIBO_RETURN_IF_ERROR(Get(t, "algorithm", p, &algorithm));
  AIBO_ASSIGN_OR_RETURN(c->td.algorithm, learning::AlgorithmFromName(algorithm));
  AIBO_RETURN_IF_ERROR(Get(t, "memory_length", p, &c->memory_length));
  AIBO_RETURN_IF_ERROR(Get(t, "alpha", p, &c->td.alpha));
  AIBO_RETURN_IF_ERROR(Get(t, "gamma", p, &c->td.gamma));
  AIBO_RETURN_IF_ERROR(Get(t, "lambda", p, &c->td.lambda));
  AIBO_RETURN_IF_ERROR(Get(t, "instant_replays", p, &c->td.instant_replays));
  AIBO_RETURN_IF_ERROR(Get(t, "beta", p, &c->policy.beta));
  AIBO_RETURN_IF_ERROR(Get(t, "epsilon", p, &c->policy.epsilon));
  std::string policy(learning::PolicyKindName(c->policy.kind));
  AIBO_RETURN_IF_ERROR(Get(t, "policy", p, &policy));
  StatusOr<learning::PolicyKind> pk = learning::PolicyKindFromName(policy);
  if (!pk.ok()) return pk.status().WithContext("learner.policy");
  c->policy.kind = *pk;
  AIBO_RETURN_IF_ERROR(Get(t, "r_rc", p, &c->reward.remote_control_reward));
  std::string final_key =
      c->reward.final_key == learning::FinalKey::kState ? "state" : "transition";
  AIBO_RETURN_IF_ERROR(Get(t, "final_key", p, &final_key));
  if (final_key == "state") {
    c->reward.final_key = learning::FinalKey::kState;
  } else if (final_key == "transition") {
    c->reward.final_key = learning::FinalKey::kTransition;
  } else {
    return InvalidArgumentError("learner.final_key: '" + final_key +
                                "' (state or transition)");
  }
  AIBO_RETURN_IF_ERROR(Get(t, "resolve_by_evidence", p, &c->reward.resolve_by_evidence));
  AIBO_RETURN_IF_ERROR(
      Get(t, "skip_revisited_finals", p, &c->reward.skip_revisited_finals));
  std::string rc_key =
      c->reward.rc_key == learning::FinalKey::kState ? "state" : "transition";
  AIBO_RETURN_IF_ERROR(Get(t, "rc_key", p, &rc_key));
  if (rc_key != "state" && rc_key != "transition") {
    return InvalidArgumentError("learner.rc_key: '" + rc_key + "' (state or transition)");
  }
  c->reward.rc_key =
      rc_key == "state" ? learning::FinalKey::kState : learning::FinalKey::kTransition;
  std::string final_value =
      c->reward.final_value == learning::FinalValue::kMean ? "mean" : "verdict";
  AIBO_RETURN_IF_ERROR(Get(t, "final_value", p, &final_value));
  if (final_value != "verdict" && final_value != "mean") {
    return InvalidArgumentError("learner.final_value: '" + final_value +
                                "' (verdict or mean)");
  }
  c->reward.final_value = final_value == "mean" ? learning::FinalValue::kMean
                                                : learning::FinalValue::kVerdict;
  AIBO_RETURN_IF_ERROR(Get(t, "final_prior", p, &c->reward.final_prior));
  AIBO_RETURN_IF_ERROR(Get(t, "confirm_finals", p, &c->reward.confirm_finals));
  AIBO_RETURN_IF_ERROR(
      Get(t, "finals_judge_commands", p, &c->reward.finals_judge_commands));
  AIBO_RETURN_IF_ERROR(Get(t, "untried_below_taught", p, &c->untried_below_taught));
  AIBO_RETURN_IF_ERROR(Get(t, "count_passages", p, &c->reward.count_passages));
  AIBO_RETURN_IF_ERROR(
      Get(t, "weigh_by_consistency", p, &c->reward.weigh_by_consistency));
  if (const toml::array* a = t.get_as<toml::array>("actions")) {
    std::vector<std::string> names;
    for (const auto& e : *a) {
      auto v = e.value<std::string>();
      if (!v) return InvalidArgumentError("learner.actions: expected snake_case names");
      names.push_back(*v);
    }
    StatusOr<learning::ActionSet> set = learning::ActionSet::FromNames(names);
    if (!set.ok()) return set.status().WithContext("learner.actions");
    c->actions = *set;
  }
  AIBO_RETURN_IF_ERROR((GetList<std::string, std::string>(
      t, "fill_unvisited", "learner.", "sensor names", &c->fill_unvisited)));
  if (t.contains("feedback_delay_ms")) {
    std::vector<int> ms;
    AIBO_RETURN_IF_ERROR(GetIntList(t, "feedback_delay_ms", p, &ms));
    if (ms.size() != 2) {
      return InvalidArgumentError(
          "learner.feedback_delay_ms: expected [min, max] in milliseconds, got " +
          std::to_string(ms.size()) + " numbers");
    }
    c->feedback_delay = learning::FeedbackDelay{ms[0], ms[1]};
  }
  if (const toml::array* a = t.get_as<toml::array>("sensors")) {
    c->sensors.clear();
    int i = 0;
    for (const auto& e : *a) {
      const toml::table* s = e.as_table();
      const std::string path = "learner.sensors[" + std::to_string(i++) + "].";
      if (s == nullptr) return InvalidArgumentError(path + ": not a table");
      AIBO_ASSIGN_OR_RETURN(learning::SensorSpec spec, ParseSensor(*s, path));
      c->sensors.push_back(std::move(spec));
    }
  }
  return Status::Ok();
}

// A TOML basic string: quotes and backslashes escaped, and control
// characters as \uXXXX, which TOML forbids raw in a basic string.
std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    const auto b = static_cast<unsigned char>(ch);
    if (b < 0x20 || b == 0x7f) {
      char buf[7];
      std::snprintf(buf, sizeof buf, "\\u%04X", b);
      out += buf;
      continue;
    }
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

template <typename T>
std::string List(const std::vector<T>& v) {
  std::ostringstream o;
  o << "[";
  for (size_t i = 0; i < v.size(); ++i) o << (i ? ", " : "") << v[i];
  o << "]";
  return o.str();
}

}  // namespace

std::string LocalSocketOf(const DaemonConfig& c) {
  if (c.local_socket.has_value()) return *c.local_socket;
  const char* runtime = std::getenv("RUNTIME_DIRECTORY");
  // systemd may list several directories, separated by ':'.
  if (runtime != nullptr && *runtime != '\0') {
    const std::string first =
        std::string(runtime).substr(0, std::string(runtime).find(':'));
    return "unix:" + first + "/aibod.sock";
  }
  if (c.state_dir.empty()) return "";
  return "unix:" + c.state_dir + "/aibod.sock";
}

StatusOr<unsigned> LocalSocketMode(const std::string& text) {
  unsigned mode = 0;
  bool ok = !text.empty() && text.size() <= 4;
  for (char ch : text) {
    ok = ok && ch >= '0' && ch <= '7';
    mode = mode * 8 + static_cast<unsigned>(ch - '0');
  }
  if (!ok || mode > 0777) {
    return InvalidArgumentError(
        "local_socket_mode: expected an octal mode such as '0660', got '" +
        QuoteForError(text) + "'");
  }
  return mode;
}

DaemonConfig DefaultDaemonConfig() {
  DaemonConfig c;
  learning::SensorSpec ball{"Pink_Ball", *Discretizer::Integer(0, 1), std::nullopt};
  c.learner.sensors.push_back(ball);
  c.learner.memory_length = 3;
  SetCustomDefaults(&c.learner);
  learning::ApplyProfile(
      c.learner_profile, [](std::string_view) { return false; }, &c.learner);
  learning::ApplyDreamProfile(c.learner_profile, &c.dreaming);
  return c;
}

Status ParseDaemonConfig(std::string_view text, DaemonConfig* c) {
  toml::table root;
  try {
    root = toml::parse(text);
  } catch (const toml::parse_error& e) {
    std::ostringstream m;
    m << "config: " << e.description() << " at line " << e.source().begin.line;
    return InvalidArgumentError(m.str());
  }
  AIBO_RETURN_IF_ERROR(CheckKnownKeys(root, "", kRootKeys));
  AIBO_RETURN_IF_ERROR(Get(root, "listen", "", &c->listen));
  if (root.contains("local_socket")) {
    std::string local;
    AIBO_RETURN_IF_ERROR(Get(root, "local_socket", "", &local));
    c->local_socket = local;
  }
  AIBO_RETURN_IF_ERROR(Get(root, "local_socket_mode", "", &c->local_socket_mode));
  AIBO_RETURN_IF_ERROR(Get(root, "local_socket_group", "", &c->local_socket_group));
  AIBO_RETURN_IF_ERROR(Get(root, "local_role", "", &c->local_role));
  AIBO_RETURN_IF_ERROR(Get(root, "port_file", "", &c->port_file));
  AIBO_RETURN_IF_ERROR(Get(root, "state_dir", "", &c->state_dir));
  AIBO_RETURN_IF_ERROR(Get(root, "log_level", "", &c->log_level));
  AIBO_RETURN_IF_ERROR(Get(root, "mode", "", &c->mode));
  AIBO_RETURN_IF_ERROR(Get(root, "metrics_listen", "", &c->metrics_listen));
  AIBO_RETURN_IF_ERROR(Get(root, "metrics_public", "", &c->metrics_public));
  AIBO_RETURN_IF_ERROR(Get(root, "lease_timeout_ms", "", &c->lease_timeout_ms));
  AIBO_RETURN_IF_ERROR(Get(root, "action_timeout_ms", "", &c->action_timeout_ms));
  AIBO_RETURN_IF_ERROR(Get(root, "event_queue", "", &c->event_queue));
  AIBO_RETURN_IF_ERROR(Get(root, "max_message_bytes", "", &c->max_message_bytes));
  AIBO_RETURN_IF_ERROR(Get(root, "seed", "", &c->seed));
  AIBO_RETURN_IF_ERROR(Get(root, "snapshot_every", "", &c->snapshot_every));
  {
    int64_t max_pages = static_cast<int64_t>(c->store_max_pages);
    AIBO_RETURN_IF_ERROR(Get(root, "store_max_pages", "", &max_pages));
    if (max_pages < 0) {
      return InvalidArgumentError("store_max_pages must be >= 0 (0: no cap), got " +
                                  std::to_string(max_pages));
    }
    c->store_max_pages = static_cast<uint64_t>(max_pages);
  }
  AIBO_RETURN_IF_ERROR(Get(root, "touch_feedback", "", &c->touch_feedback));
  AIBO_RETURN_IF_ERROR(Get(root, "touch_debounce_ms", "", &c->touch_debounce_ms));
  AIBO_RETURN_IF_ERROR(Get(root, "ending_feedback_ms", "", &c->ending_feedback_ms));
  AIBO_RETURN_IF_ERROR(GetIntList(root, "praise_voice_ids", "", &c->praise_voice_ids));
  AIBO_RETURN_IF_ERROR(GetIntList(root, "scold_voice_ids", "", &c->scold_voice_ids));
  if (const toml::table* s = root.get_as<toml::table>("security")) {
    AIBO_RETURN_IF_ERROR(CheckKnownKeys(*s, "security", kSecurityKeys));
    AIBO_RETURN_IF_ERROR(Get(*s, "tls_cert", "security.", &c->security.tls_cert));
    AIBO_RETURN_IF_ERROR(Get(*s, "tls_key", "security.", &c->security.tls_key));
    AIBO_RETURN_IF_ERROR(
        Get(*s, "tls_client_ca", "security.", &c->security.tls_client_ca));
    AIBO_RETURN_IF_ERROR(Get(*s, "token_file", "security.", &c->security.token_file));
  }
  if (const toml::table* t = root.get_as<toml::table>("limits")) {
    AIBO_RETURN_IF_ERROR(CheckKnownKeys(*t, "limits", LimitKeys()));
    for (const LimitField& f : kLimitFields) {
      AIBO_RETURN_IF_ERROR(Get(*t, f.name, "limits.", &(c->limits.*f.field)));
    }
  }
  const toml::table* l = root.get_as<toml::table>("learner");
  if (l != nullptr) {
    AIBO_RETURN_IF_ERROR(ParseLearner(*l, &c->learner, &c->learner_profile));
  }
  learning::ApplyProfile(
      c->learner_profile,
      [l](std::string_view key) { return l != nullptr && l->contains(key); },
      &c->learner);
  learning::ApplyDreamProfile(c->learner_profile, &c->dreaming);
  if (const toml::table* d = root.get_as<toml::table>("dreaming")) {
    AIBO_RETURN_IF_ERROR(CheckKnownKeys(*d, "dreaming", kDreamingKeys));
    AIBO_RETURN_IF_ERROR(CheckDreamProfile(*d, c->learner_profile));
    learning::DreamOptions& o = c->dreaming;
    const char* p = "dreaming.";
    AIBO_RETURN_IF_ERROR(Get(*d, "max_passes", p, &o.max_passes));
    AIBO_RETURN_IF_ERROR(Get(*d, "tolerance", p, &o.tolerance));
    AIBO_RETURN_IF_ERROR(Get(*d, "rbf", p, &o.rbf));
    AIBO_RETURN_IF_ERROR(GetDoubleList(*d, "rbf_width", p, &o.rbf_width));
    AIBO_RETURN_IF_ERROR(Get(*d, "fading_memory", p, &o.fading_memory));
    AIBO_RETURN_IF_ERROR(Get(*d, "fading_decay", p, &o.fading_decay));
    AIBO_RETURN_IF_ERROR(Get(*d, "fading_slots", p, &o.fading_slots));
    AIBO_RETURN_IF_ERROR(Get(*d, "model_replay", p, &o.model_replay));
    AIBO_RETURN_IF_ERROR(Get(*d, "planning_updates", p, &o.planning_updates));
    AIBO_RETURN_IF_ERROR(Get(*d, "threads", p, &o.threads));
  }
  return Status::Ok();
}

Status LoadDaemonConfigFile(const std::string& path, DaemonConfig* config) {
  std::ifstream in(path);
  if (!in) return NotFoundError("--config: cannot read '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  return ParseDaemonConfig(text.str(), config).WithContext(path);
}

Status ValidateDaemonConfig(const DaemonConfig& c) {
  auto range = [](const char* field, int v, int lo, int hi) -> Status {
    if (v >= lo && v <= hi) return Status::Ok();
    return InvalidArgumentError(std::string(field) + " must be in " + std::to_string(lo) +
                                ".." + std::to_string(hi) + ", got " + std::to_string(v));
  };
  AIBO_RETURN_IF_ERROR(range("lease_timeout_ms", c.lease_timeout_ms, 10, 600000));
  AIBO_RETURN_IF_ERROR(range("action_timeout_ms", c.action_timeout_ms, 10, 600000));
  AIBO_RETURN_IF_ERROR(range("event_queue", c.event_queue, 1, 1 << 20));
  AIBO_RETURN_IF_ERROR(range("ending_feedback_ms", c.ending_feedback_ms, 0, 600000));
  AIBO_RETURN_IF_ERROR(range("touch_debounce_ms", c.touch_debounce_ms, 0, 60000));
  AIBO_RETURN_IF_ERROR(range("max_message_bytes", c.max_message_bytes, 1024, 64 << 20));
  for (const LimitField& f : kLimitFields) {
    const std::string name = std::string("limits.") + f.name;
    AIBO_RETURN_IF_ERROR(range(name.c_str(), c.limits.*f.field, f.min, f.max));
  }
  // SQLite's largest max_page_count.
  if (c.store_max_pages > 4294967294ull) {
    return InvalidArgumentError("store_max_pages must be at most 4294967294, got " +
                                std::to_string(c.store_max_pages));
  }
  const std::string local = LocalSocketOf(c);
  if (c.listen.empty() && local.empty()) {
    return InvalidArgumentError(
        "listen and local_socket are both off; aibod needs at least one of them");
  }
  if (c.listen.rfind("unix", 0) == 0) {
    return InvalidArgumentError("listen: '" + QuoteForError(c.listen) +
                                "' is a Unix socket; set it as local_socket (listen is "
                                "the TCP address)");
  }
  if (!local.empty() && (local.rfind("unix:/", 0) != 0)) {
    return InvalidArgumentError(
        "local_socket: expected 'unix:/absolute/path' or '', got '" +
        QuoteForError(local) + "'");
  }
  AIBO_RETURN_IF_ERROR(LocalSocketMode(c.local_socket_mode).status());
  if (!RoleFromName(c.local_role).has_value()) {
    return InvalidArgumentError("local_role: unknown role '" +
                                QuoteForError(c.local_role) +
                                "' (viewer, operator or robot)");
  }
  static constexpr const char* kLevels[] = {"trace", "debug",    "info", "warn",
                                            "error", "critical", "off"};
  bool level_ok = false;
  for (const char* l : kLevels) level_ok = level_ok || c.log_level == l;
  if (!level_ok)
    return InvalidArgumentError("log_level: unknown level '" + c.log_level + "'");
  if (!c.metrics_listen.empty() && !c.metrics_public &&
      !IsLoopbackAddress(c.metrics_listen)) {
    return InvalidArgumentError(
        "metrics_listen: '" + QuoteForError(c.metrics_listen) +
        "' is not a loopback address, and /metrics has no authentication; set "
        "metrics_public = true to serve it to other hosts anyway");
  }
  if (c.security.tls_cert.empty() != c.security.tls_key.empty()) {
    return InvalidArgumentError("security: tls_cert and tls_key go together");
  }
  AIBO_RETURN_IF_ERROR(learning::ValidateConfig(c.learner).WithContext("learner"));
  // Everything aibod's learner will refuse at start, so --print-config (and
  // aibo-teacher check) reports it too.
  StatusOr<learning::StateSpace> space = learning::StateSpace::Create(
      c.learner.sensors, c.learner.actions, c.learner.memory_length);
  if (!space.ok()) return space.status().WithContext("learner");
  AIBO_RETURN_IF_ERROR(
      learning::ValidateConfigForSpace(c.learner, *space).WithContext("learner"));
  return learning::ValidateDreamOptions(*space, c.dreaming).WithContext("dreaming");
}

std::string DaemonConfigToToml(const DaemonConfig& c) {
  static constexpr const char* kKinds[] = {"equal_width", "edges",     "log",
                                           "quantile",    "value_map", "integer"};
  std::ostringstream o;
  o << "listen = " << Quote(c.listen) << "\n"
    << "local_socket = " << Quote(LocalSocketOf(c)) << "\n"
    << "local_socket_mode = " << Quote(c.local_socket_mode) << "\n"
    << "local_socket_group = " << Quote(c.local_socket_group) << "\n"
    << "local_role = " << Quote(c.local_role) << "\n"
    << "port_file = " << Quote(c.port_file) << "\n"
    << "state_dir = " << Quote(c.state_dir) << "\n"
    << "log_level = " << Quote(c.log_level) << "\n"
    << "mode = " << Quote(c.mode) << "\n"
    << "metrics_listen = " << Quote(c.metrics_listen) << "\n"
    << "metrics_public = " << (c.metrics_public ? "true" : "false") << "\n"
    << "lease_timeout_ms = " << c.lease_timeout_ms << "\n"
    << "action_timeout_ms = " << c.action_timeout_ms << "\n"
    << "event_queue = " << c.event_queue << "\n"
    << "max_message_bytes = " << c.max_message_bytes << "\n"
    << "seed = " << c.seed << "\n"
    << "snapshot_every = " << c.snapshot_every << "\n"
    << "store_max_pages = " << c.store_max_pages << "\n"
    << "touch_feedback = " << (c.touch_feedback ? "true" : "false") << "\n"
    << "touch_debounce_ms = " << c.touch_debounce_ms << "\n"
    << "ending_feedback_ms = " << c.ending_feedback_ms << "\n"
    << "praise_voice_ids = " << List(c.praise_voice_ids) << "\n"
    << "scold_voice_ids = " << List(c.scold_voice_ids) << "\n\n"
    << "[security]\n"
    << "tls_cert = " << Quote(c.security.tls_cert) << "\n"
    << "tls_key = " << Quote(c.security.tls_key) << "\n"
    << "tls_client_ca = " << Quote(c.security.tls_client_ca) << "\n"
    << "token_file = " << Quote(c.security.token_file) << "\n\n";
  o << "[limits]\n";
  for (const LimitField& f : kLimitFields)
    o << f.name << " = " << c.limits.*f.field << "\n";
  o << "\n";
  {
    const learning::DreamOptions& d = c.dreaming;
    std::ostringstream w;
    w.precision(17);
    w << "[";
    for (size_t i = 0; i < d.rbf_width.size(); ++i)
      w << (i ? ", " : "") << d.rbf_width[i];
    w << "]";
    // What the profile fixes is commented out, as in [learner].
    const char* f =
        c.learner_profile == learning::LearnerProfile::kRecommended ? "# " : "";
    o << "[dreaming]\n"
      << "max_passes = " << d.max_passes << "\n"
      << "tolerance = " << d.tolerance << "\n"
      << f << "rbf = " << (d.rbf ? "true" : "false") << "\n"
      << f << "rbf_width = " << w.str() << "\n"
      << f << "fading_memory = " << (d.fading_memory ? "true" : "false") << "\n"
      << f << "fading_decay = " << d.fading_decay << "\n"
      << f << "fading_slots = " << d.fading_slots << "\n"
      << f << "model_replay = " << (d.model_replay ? "true" : "false") << "\n"
      << "planning_updates = " << d.planning_updates << "\n"
      << "threads = " << d.threads << "\n\n";
  }
  const learning::LearnerConfig& l = c.learner;
  // 15 digits print what people write (0.3, not 0.29999999999999999).
  o.precision(15);
  auto str = [&](auto v) {
    std::ostringstream x;
    x.precision(15);
    x << v;
    return x.str();
  };
  auto flag = [](bool b) { return std::string(b ? "true" : "false"); };
  auto key_name = [](learning::FinalKey k) {
    return std::string(k == learning::FinalKey::kState ? "\"state\"" : "\"transition\"");
  };
  std::string fill = "[";
  for (size_t i = 0; i < l.fill_unvisited.size(); ++i) {
    fill += (i ? ", " : "") + Quote(l.fill_unvisited[i]);
  }
  fill += "]";
  const std::pair<std::string_view, std::string> lines[] = {
      {"algorithm", Quote(std::string(learning::AlgorithmName(l.td.algorithm)))},
      {"memory_length", str(l.memory_length)},
      {"alpha", str(l.td.alpha)},
      {"gamma", str(l.td.gamma)},
      {"lambda", str(l.td.lambda)},
      {"instant_replays", str(l.td.instant_replays)},
      {"policy", Quote(std::string(learning::PolicyKindName(l.policy.kind)))},
      {"beta", str(l.policy.beta)},
      {"epsilon", str(l.policy.epsilon)},
      {"r_rc", str(l.reward.remote_control_reward)},
      {"final_key", key_name(l.reward.final_key)},
      {"resolve_by_evidence", flag(l.reward.resolve_by_evidence)},
      {"skip_revisited_finals", flag(l.reward.skip_revisited_finals)},
      {"rc_key", key_name(l.reward.rc_key)},
      {"final_value",
       l.reward.final_value == learning::FinalValue::kMean ? "\"mean\"" : "\"verdict\""},
      {"final_prior", str(l.reward.final_prior)},
      {"confirm_finals", str(l.reward.confirm_finals)},
      {"finals_judge_commands", flag(l.reward.finals_judge_commands)},
      {"untried_below_taught", flag(l.untried_below_taught)},
      {"count_passages", flag(l.reward.count_passages)},
      {"weigh_by_consistency", flag(l.reward.weigh_by_consistency)},
      {"fill_unvisited", fill},
      {"feedback_delay_ms",
       List(std::vector<int>{l.feedback_delay.min_ms, l.feedback_delay.max_ms})},
  };
  o << "[learner]\n"
    << "profile = " << Quote(std::string(learning::LearnerProfileName(c.learner_profile)))
    << "\n"
    << "kind = " << (l.kind == learning::LearnerKind::kTd ? "\"td\"" : "\"baseline\"")
    << "\n";
  // What the profile fixes is shown, commented out: the output reads back.
  for (const auto& [key, value] : lines) {
    const bool fixed = !learning::FixedByProfile(c.learner_profile, key).ok();
    o << (fixed ? "# " : "") << key << " = " << value
      << (fixed ? "  # the profile's" : "") << "\n";
  }
  o << "actions = [";
  for (int i = 0; i < l.actions.size(); ++i) {
    o << (i ? ", " : "") << Quote(std::string(learning::ActionName(l.actions.at(i))));
  }
  o << "]\n";
  for (const learning::SensorSpec& s : l.sensors) {
    const Discretizer& d = s.discretizer;
    o << "\n[[learner.sensors]]\nname = " << Quote(s.name)
      << "\nkind = " << Quote(kKinds[static_cast<int>(d.kind())]) << "\n";
    switch (d.kind()) {
      case Discretizer::Kind::kValueMap: {
        o << "default_class = " << d.default_class() << "\nclasses = " << d.radix()
          << "\nmap = [";
        for (size_t i = 0; i < d.value_map().size(); ++i) {
          o << (i ? ", " : "") << "[" << d.value_map()[i].first << ", "
            << d.value_map()[i].second << "]";
        }
        o << "]\n";
        break;
      }
      case Discretizer::Kind::kEdges:
      case Discretizer::Kind::kQuantile:
        // A quantile discretizer prints as the edges it computed.
        o << "min = " << d.min() << "\nmax = " << d.max()
          << "\nedges = " << List(d.edges()) << "\n";
        break;
      default:
        o << "min = " << d.min() << "\nmax = " << d.max() << "\nbins = " << d.radix()
          << "\n";
    }
    if (s.mask) {
      o << "mask = { gate = " << Quote(s.mask->gate)
        << ", gate_bin = " << s.mask->gate_bin << ", preset_bin = " << s.mask->preset_bin
        << " }\n";
    }
  }
  return o.str();
}

std::vector<std::string> LiveChanges(const DaemonConfig& a, const DaemonConfig& b) {
  std::vector<std::string> out;
  if (a.log_level != b.log_level) out.push_back("log_level");
  if (a.lease_timeout_ms != b.lease_timeout_ms) out.push_back("lease_timeout_ms");
  if (a.action_timeout_ms != b.action_timeout_ms) out.push_back("action_timeout_ms");
  if (a.event_queue != b.event_queue) out.push_back("event_queue");
  // Only the policy: replays use the recorded actions, so beta cannot make the
  // log and the table disagree; alpha, gamma, lambda and r_rc can.
  if (a.learner.policy.beta != b.learner.policy.beta) out.push_back("learner.beta");
  return out;
}

std::vector<std::string> RestartChanges(const DaemonConfig& a, const DaemonConfig& b) {
  std::vector<std::string> out;
  if (a.listen != b.listen) out.push_back("listen");
  if (LocalSocketOf(a) != LocalSocketOf(b) ||
      a.local_socket_mode != b.local_socket_mode ||
      a.local_socket_group != b.local_socket_group) {
    out.push_back("local_socket");
  }
  if (a.local_role != b.local_role) out.push_back("local_role");
  if (a.state_dir != b.state_dir) out.push_back("state_dir");
  if (a.store_max_pages != b.store_max_pages) out.push_back("store_max_pages");
  if (a.ending_feedback_ms != b.ending_feedback_ms) out.push_back("ending_feedback_ms");
  if (a.metrics_listen != b.metrics_listen) out.push_back("metrics_listen");
  if (a.metrics_public != b.metrics_public) out.push_back("metrics_public");
  if (a.touch_debounce_ms != b.touch_debounce_ms) out.push_back("touch_debounce_ms");
  for (const LimitField& f : kLimitFields) {
    if (a.limits.*f.field != b.limits.*f.field)
      out.push_back(std::string("limits.") + f.name);
  }
  if (a.security.tls_cert != b.security.tls_cert ||
      a.security.tls_key != b.security.tls_key ||
      a.security.token_file != b.security.token_file) {
    out.push_back("security");
  }
  if (a.learner.td.alpha != b.learner.td.alpha) out.push_back("learner.alpha");
  if (a.learner.td.gamma != b.learner.td.gamma) out.push_back("learner.gamma");
  if (a.learner.td.lambda != b.learner.td.lambda) out.push_back("learner.lambda");
  if (a.learner.reward.remote_control_reward != b.learner.reward.remote_control_reward) {
    out.push_back("learner.r_rc");
  }
  const learning::RewardOptions& ra = a.learner.reward;
  const learning::RewardOptions& rb = b.learner.reward;
  if (ra.final_key != rb.final_key) out.push_back("learner.final_key");
  if (ra.resolve_by_evidence != rb.resolve_by_evidence) {
    out.push_back("learner.resolve_by_evidence");
  }
  if (ra.skip_revisited_finals != rb.skip_revisited_finals) {
    out.push_back("learner.skip_revisited_finals");
  }
  if (ra.rc_key != rb.rc_key) out.push_back("learner.rc_key");
  if (ra.final_value != rb.final_value) out.push_back("learner.final_value");
  if (ra.final_prior != rb.final_prior) out.push_back("learner.final_prior");
  if (ra.confirm_finals != rb.confirm_finals) out.push_back("learner.confirm_finals");
  if (ra.finals_judge_commands != rb.finals_judge_commands) {
    out.push_back("learner.finals_judge_commands");
  }
  if (ra.count_passages != rb.count_passages) out.push_back("learner.count_passages");
  if (ra.weigh_by_consistency != rb.weigh_by_consistency) {
    out.push_back("learner.weigh_by_consistency");
  }
  if (a.learner.untried_below_taught != b.learner.untried_below_taught) {
    out.push_back("learner.untried_below_taught");
  }
  if (a.learner_profile != b.learner_profile) out.push_back("learner.profile");
  if (a.learner.fill_unvisited != b.learner.fill_unvisited) {
    out.push_back("learner.fill_unvisited");
  }
  if (a.learner.feedback_delay.min_ms != b.learner.feedback_delay.min_ms ||
      a.learner.feedback_delay.max_ms != b.learner.feedback_delay.max_ms) {
    out.push_back("learner.feedback_delay_ms");
  }
  if (a.learner.memory_length != b.learner.memory_length) {
    out.push_back("learner.memory_length");
  }
  if (!(a.learner.actions == b.learner.actions)) out.push_back("learner.actions");
  if (a.learner.sensors.size() != b.learner.sensors.size())
    out.push_back("learner.sensors");
  return out;
}

}  // namespace aibo::server
