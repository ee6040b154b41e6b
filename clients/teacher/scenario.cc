#include "clients/teacher/scenario.h"

#include <toml++/toml.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "learning/actions.h"
#include "learning/learner_profile.h"

namespace aibo::teacher {
namespace {

// The wire id of a Table 3 action name; INVALID_ARGUMENT naming an unknown one.
StatusOr<int> ActionIdByName(std::string_view name) {
  AIBO_ASSIGN_OR_RETURN(const learning::ActionId id, learning::ActionFromName(name));
  return static_cast<int>(id);
}

// Where the text came from, and the fields the command line set: an error in
// one names how it was given ("--feedback-delay -5"), not a line of the file.
struct Source {
  std::string origin;
  std::map<std::string, std::string> given_as;  // Table::Field -> Override::given_as()
};

// Reads one TOML table, remembering which keys were used so that any other
// key is refused with its line.
class Table {
 public:
  Table(const toml::table& t, const Source& source, std::string path)
      : t_(t), source_(source), path_(std::move(path)) {}

  Status Error(const toml::node* at, std::string_view key,
               const std::string& what) const {
    const std::string field = Field(key);
    std::string where = source_.origin;
    if (auto given = source_.given_as.find(field); given != source_.given_as.end()) {
      where += ": " + given->second;
    } else {
      const toml::node* n = at != nullptr ? at : &t_;
      if (n->source().begin.line > 0)
        where += ":" + std::to_string(n->source().begin.line);
    }
    return InvalidArgumentError(where + ": " + field + ": " + what);
  }
  std::string Field(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }
  const toml::node* Node(std::string_view key) {
    used_.insert(std::string(key));
    return t_.get(key);
  }
  bool Has(std::string_view key) const { return t_.contains(key); }

  template <typename T>
  Status Get(std::string_view key, T* out) {
    const toml::node* n = Node(key);
    if (n == nullptr) return Status::Ok();
    if constexpr (std::is_same_v<T, bool>) {
      if (auto v = n->value_exact<bool>()) return *out = *v, Status::Ok();
      return Error(n, key, "expected true or false");
    } else if constexpr (std::is_integral_v<T>) {
      if (auto v = n->value_exact<int64_t>())
        return *out = static_cast<T>(*v), Status::Ok();
      return Error(n, key, "expected an integer");
    } else if constexpr (std::is_floating_point_v<T>) {
      if (auto v = n->value<double>()) return *out = *v, Status::Ok();
      return Error(n, key, "expected a number");
    } else {
      if (auto v = n->value_exact<std::string>()) return *out = *v, Status::Ok();
      return Error(n, key, "expected a string");
    }
  }
  Status Required(std::string_view key) const {
    if (t_.contains(key)) return Status::Ok();
    return Error(nullptr, key, "required");
  }
  Status GetCondition(std::string_view key, std::optional<Condition>* out) {
    std::string text;
    AIBO_RETURN_IF_ERROR(Get(key, &text));
    if (!Has(key)) return Status::Ok();
    StatusOr<Condition> c = Condition::Parse(text);
    if (!c.ok()) return Error(t_.get(key), key, c.status().message());
    *out = *c;
    return Status::Ok();
  }
  Status GetActions(std::string_view key, std::vector<int>* out) {
    const toml::node* n = Node(key);
    if (n == nullptr) return Status::Ok();
    const toml::array* a = n->as_array();
    if (a == nullptr) return Error(n, key, "expected a list of action names");
    out->clear();
    for (const toml::node& e : *a) {
      auto name = e.value_exact<std::string>();
      if (!name) return Error(&e, key, "expected action names (strings)");
      StatusOr<int> id = ActionIdByName(*name);
      if (!id.ok()) return Error(&e, key, id.status().message());
      out->push_back(*id);
    }
    return Status::Ok();
  }
  Status GetAction(std::string_view key, int* out) {
    std::string name;
    AIBO_RETURN_IF_ERROR(Get(key, &name));
    if (!Has(key)) return Status::Ok();
    StatusOr<int> id = ActionIdByName(name);
    if (!id.ok()) return Error(t_.get(key), key, id.status().message());
    *out = *id;
    return Status::Ok();
  }
  Status GetNumbers(std::string_view key, std::vector<double>* out) {
    const toml::node* n = Node(key);
    if (n == nullptr) return Status::Ok();
    const toml::array* a = n->as_array();
    if (a == nullptr) return Error(n, key, "expected a list of numbers");
    out->clear();
    for (const toml::node& e : *a) {
      auto v = e.value<double>();
      if (!v) return Error(&e, key, "expected numbers");
      out->push_back(*v);
    }
    return Status::Ok();
  }
  Status GetRange(std::string_view key, double* lo, double* hi) {
    std::vector<double> v;
    const bool present = Has(key);
    AIBO_RETURN_IF_ERROR(GetNumbers(key, &v));
    if (!present) return Status::Ok();
    if (v.size() != 2 || v[0] > v[1]) {
      return Error(t_.get(key), key, "expected [min, max] with min <= max");
    }
    *lo = v[0];
    *hi = v[1];
    return Status::Ok();
  }
  // Array of tables under key, each read by `read`.
  template <typename F>
  Status Each(std::string_view key, F read) {
    const toml::node* n = Node(key);
    if (n == nullptr) return Status::Ok();
    const toml::array* a = n->as_array();
    if (a == nullptr) return Error(n, key, "expected [[" + Field(key) + "]] tables");
    int i = 0;
    for (const toml::node& e : *a) {
      const toml::table* t = e.as_table();
      const std::string path = Field(key) + "[" + std::to_string(i) + "]";
      if (t == nullptr)
        return Error(&e, key, "entry " + std::to_string(i) + " is not a table");
      Table sub(*t, source_, path);
      AIBO_RETURN_IF_ERROR(read(sub, i));
      AIBO_RETURN_IF_ERROR(sub.Finish());
      ++i;
    }
    return Status::Ok();
  }
  template <typename F>
  Status Sub(std::string_view key, bool required, F read) {
    const toml::node* n = Node(key);
    if (n == nullptr) {
      return required
                 ? Error(nullptr, key, "required section [" + Field(key) + "] is missing")
                 : Status::Ok();
    }
    const toml::table* t = n->as_table();
    if (t == nullptr) return Error(n, key, "expected a table");
    Table sub(*t, source_, Field(key));
    AIBO_RETURN_IF_ERROR(read(sub));
    return sub.Finish();
  }
  // Refuses any key not read.
  Status Finish() const {
    for (auto&& [k, v] : t_) {
      if (!used_.count(std::string(k.str()))) {
        std::string known;
        for (const auto& u : used_) known += (known.empty() ? "" : ", ") + u;
        return Error(&v, k.str(), "unknown key (known here: " + known + ")");
      }
    }
    return Status::Ok();
  }
  const toml::table& raw() const { return t_; }
  const Source& source() const { return source_; }

 private:
  const toml::table& t_;
  const Source& source_;
  std::string path_;
  std::set<std::string> used_;
};

// The [learner] keys beside the learning parameters (learner_profile.h).
// feedback_delay_ms is the person's: how late their feedback comes.
const char* const kLearnerTaskKeys[] = {"profile", "kind",    "memory_length", "fill_unvisited",
                                        "actions", "sensors", "feedback_delay_ms"};
const char* const kSensorKeys[] = {"name",          "kind",    "min",     "max",
                                   "bins",          "edges",   "samples", "map",
                                   "default_class", "classes", "mask"};

Status ParseLearner(Table& t, Scenario* s) {
  for (const char* k : kLearnerTaskKeys) (void)t.Node(k);
  for (std::string_view k : learning::LearningParameterKeys()) (void)t.Node(k);
  AIBO_RETURN_IF_ERROR(t.Required("sensors"));
  s->learner_kind = "td";
  {
    Table probe(t.raw(), t.source(), "learner");
    AIBO_RETURN_IF_ERROR(probe.Get("kind", &s->learner_kind));
  }
  if (s->learner_kind != "td" && s->learner_kind != "baseline") {
    return t.Error(t.raw().get("kind"), "kind",
                   "unknown learner '" + s->learner_kind + "' (td or baseline)");
  }
  s->actions.clear();
  if (t.Has("actions")) {
    Table probe(t.raw(), t.source(), "learner");
    AIBO_RETURN_IF_ERROR(probe.GetActions("actions", &s->actions));
  } else {
    for (int i = 0; i < learning::kNumActions; ++i) s->actions.push_back(i);
  }
  const toml::array* sensors = t.raw().get_as<toml::array>("sensors");
  if (sensors == nullptr) {
    return t.Error(t.raw().get("sensors"), "sensors",
                   "expected [[learner.sensors]] tables");
  }
  for (size_t i = 0; i < sensors->size(); ++i) {
    const toml::table* st = sensors->get(i)->as_table();
    if (st == nullptr) return t.Error(sensors->get(i), "sensors", "not a table");
    Table sensor(*st, t.source(), "learner.sensors[" + std::to_string(i) + "]");
    for (const char* k : kSensorKeys) (void)sensor.Node(k);
    AIBO_RETURN_IF_ERROR(sensor.Required("name"));
    AIBO_RETURN_IF_ERROR(sensor.Finish());
  }
  return t.Finish();
}

// aibod's [learner]: the scenario's. A scripted person who judges at once is
// not the person the recommended profile's delay credit describes
// (learning::kPersonDelay), so unless the scenario says how late its person
// is, aibod is told there is no delay to credit.
std::string LearnerToml(toml::table learner, const TeacherSettings& person) {
  const std::string profile = learner["profile"].value_or(std::string("recommended"));
  if (person.feedback_delay_ms == 0 && profile == "recommended" &&
      !learner.contains("feedback_delay_ms")) {
    learner.insert("feedback_delay_ms", toml::array{0, 0});
  }
  toml::table root;
  root.insert("learner", std::move(learner));
  std::ostringstream out;
  out << toml::toml_formatter(root) << "\n";
  return out.str();
}

Status ParseWorld(Table& t, World* w) {
  AIBO_RETURN_IF_ERROR(t.Get("yard_width_mm", &w->yard_width_mm));
  AIBO_RETURN_IF_ERROR(t.Get("yard_depth_mm", &w->yard_depth_mm));
  AIBO_RETURN_IF_ERROR(t.Get("noise", &w->noise));
  AIBO_RETURN_IF_ERROR(t.Get("busy_lab", &w->busy_lab));
  if (const toml::node* sp = t.Node("speed")) {
    if (sp->value_exact<std::string>() == std::optional<std::string>("max")) {
      w->speed = 0.0;
    } else if (auto v = sp->value<double>(); v && *v > 0) {
      w->speed = *v;
    } else {
      return t.Error(sp, "speed", "expected a positive number or \"max\"");
    }
  }
  AIBO_RETURN_IF_ERROR(t.Get("quiet_voice_id", &w->quiet_voice_id));
  if (w->yard_width_mm <= 0 || w->yard_depth_mm <= 0) {
    return t.Error(nullptr, "yard_width_mm", "yard sizes must be > 0");
  }
  if (w->noise < 0) return t.Error(t.raw().get("noise"), "noise", "must be >= 0");
  return t.Each("ball", [&](Table& b, int) -> Status {
    BallPlacement p;
    std::string place = "none";
    AIBO_RETURN_IF_ERROR(b.Get("name", &p.name));
    AIBO_RETURN_IF_ERROR(b.Get("place", &place));
    if (place == "none")
      p.kind = BallPlacement::Kind::kNone;
    else if (place == "at")
      p.kind = BallPlacement::Kind::kAt;
    else if (place == "ahead")
      p.kind = BallPlacement::Kind::kAhead;
    else if (place == "random")
      p.kind = BallPlacement::Kind::kRandom;
    else
      return b.Error(b.raw().get("place"), "place",
                     "unknown placement '" + place + "' (none, at, ahead, random)");
    std::vector<double> at;
    AIBO_RETURN_IF_ERROR(b.GetNumbers("at_mm", &at));
    if (p.kind == BallPlacement::Kind::kAt) {
      if (at.size() != 2)
        return b.Error(b.raw().get("at_mm"), "at_mm", "expected [x, y]");
      p.x_mm = at[0];
      p.y_mm = at[1];
    }
    AIBO_RETURN_IF_ERROR(
        b.GetRange("distance_mm", &p.min_distance_mm, &p.max_distance_mm));
    AIBO_RETURN_IF_ERROR(b.GetRange("angle_deg", &p.min_angle_deg, &p.max_angle_deg));
    AIBO_RETURN_IF_ERROR(b.Get("hidden", &p.hidden));
    AIBO_RETURN_IF_ERROR(b.Get("after_actions", &p.after_actions));
    AIBO_RETURN_IF_ERROR(b.Get("weight", &p.weight));
    if (p.weight <= 0) return b.Error(b.raw().get("weight"), "weight", "must be > 0");
    if (p.after_actions < 0) {
      return b.Error(b.raw().get("after_actions"), "after_actions", "must be >= 0");
    }
    w->balls.push_back(p);
    return Status::Ok();
  });
}

Status ParseRule(Table& t, int index, Rule* r) {
  r->line = static_cast<int>(t.raw().source().begin.line);
  AIBO_RETURN_IF_ERROR(t.Get("name", &r->name));
  if (r->name.empty()) r->name = "rule " + std::to_string(index + 1);
  std::optional<Condition> when;
  AIBO_RETURN_IF_ERROR(t.Required("when"));
  AIBO_RETURN_IF_ERROR(t.GetCondition("when", &when));
  r->when = *when;
  AIBO_RETURN_IF_ERROR(t.GetActions("do", &r->sequence));
  AIBO_RETURN_IF_ERROR(t.GetActions("loop", &r->loop));
  AIBO_RETURN_IF_ERROR(t.Get("loops", &r->loops));
  AIBO_RETURN_IF_ERROR(t.GetCondition("until", &r->until));
  AIBO_RETURN_IF_ERROR(t.GetAction("hold", &r->hold));
  AIBO_RETURN_IF_ERROR(t.GetActions("then", &r->then));
  AIBO_RETURN_IF_ERROR(t.Get("say", &r->say));
  AIBO_RETURN_IF_ERROR(t.Get("say_after", &r->say_after));
  AIBO_RETURN_IF_ERROR(t.Get("latch", &r->latch));
  AIBO_RETURN_IF_ERROR(t.Get("strict", &r->strict));
  AIBO_RETURN_IF_ERROR(t.GetActions("forbid", &r->forbid));
  if (r->sequence.empty() && r->loop.empty() && r->hold < 0 && r->then.empty()) {
    return t.Error(nullptr, "do",
                   "the rule wants no action (give do, loop, hold or then)");
  }
  if (r->loops < 0) return t.Error(t.raw().get("loops"), "loops", "must be >= 0");
  if (r->until.has_value() != (r->hold >= 0)) {
    return t.Error(nullptr, r->until ? "hold" : "until",
                   "until and hold go together (hold this action until the condition)");
  }
  if (r->until && !r->finite()) {
    return t.Error(nullptr, "until", "an endless loop never reaches the hold");
  }
  if (r->say >= 0 && !r->until) {
    return t.Error(t.raw().get("say"), "say",
                   "the person speaks during a hold; give hold and until");
  }
  if (r->say > 69) return t.Error(t.raw().get("say"), "say", "voice ids are 0..69");
  return Status::Ok();
}

Status ParseBehaviour(Table& t, Behaviour* b) {
  std::string success = "pattern";
  AIBO_RETURN_IF_ERROR(t.Get("success", &success));
  if (success == "pattern") {
    b->success_on_pattern = true;
  } else {
    b->success_on_pattern = false;
    StatusOr<Condition> c = Condition::Parse(success);
    if (!c.ok())
      return t.Error(t.raw().get("success"), "success",
                     c.status().message() + " (or \"pattern\")");
    b->success = *c;
  }
  AIBO_RETURN_IF_ERROR(t.Get("max_steps", &b->max_steps));
  if (b->max_steps < 1)
    return t.Error(t.raw().get("max_steps"), "max_steps", "must be >= 1");
  AIBO_RETURN_IF_ERROR(t.Get("fail_on_wall", &b->fail_on_wall));
  AIBO_RETURN_IF_ERROR(t.Get("left_yard_steps", &b->left_yard_steps));
  const toml::node* fw = t.Node("fail_when");
  if (fw != nullptr) {
    const toml::array* a = fw->as_array();
    if (a == nullptr) return t.Error(fw, "fail_when", "expected a list of conditions");
    for (const toml::node& e : *a) {
      auto text = e.value_exact<std::string>();
      if (!text) return t.Error(&e, "fail_when", "expected condition strings");
      StatusOr<Condition> c = Condition::Parse(*text);
      if (!c.ok()) return t.Error(&e, "fail_when", c.status().message());
      b->fail_when.push_back(*c);
    }
  }
  AIBO_RETURN_IF_ERROR(t.Required("rule"));
  AIBO_RETURN_IF_ERROR(t.Each("rule", [&](Table& r, int i) -> Status {
    Rule rule;
    AIBO_RETURN_IF_ERROR(ParseRule(r, i, &rule));
    b->rules.push_back(std::move(rule));
    return Status::Ok();
  }));
  if (b->success_on_pattern && std::none_of(b->rules.begin(), b->rules.end(),
                                            [](const Rule& r) { return r.finite(); })) {
    return t.Error(t.raw().get("success"), "success",
                   "\"pattern\" needs a rule with an end (every rule loops for ever)");
  }
  return Status::Ok();
}

Status ParseTeacher(Table& t, TeacherSettings* s) {
  AIBO_RETURN_IF_ERROR(t.Get("wrong_feedback", &s->wrong_feedback));
  AIBO_RETURN_IF_ERROR(t.Get("feedback_delay_ms", &s->feedback_delay_ms));
  AIBO_RETURN_IF_ERROR(t.Get("feedback", &s->feedback));
  AIBO_RETURN_IF_ERROR(t.Get("praise_voice", &s->praise_voice));
  AIBO_RETURN_IF_ERROR(t.Get("scold_voice", &s->scold_voice));
  AIBO_RETURN_IF_ERROR(t.Get("remove_wrong_endings", &s->remove_wrong_endings));
  AIBO_RETURN_IF_ERROR(t.Get("judge_endings", &s->judge_endings));
  if (s->wrong_feedback < 0 || s->wrong_feedback > 1) {
    return t.Error(t.raw().get("wrong_feedback"), "wrong_feedback", "must be in 0..1");
  }
  if (s->feedback_delay_ms < 0) {
    return t.Error(t.raw().get("feedback_delay_ms"), "feedback_delay_ms", "must be >= 0");
  }
  if (s->feedback != "teleop" && s->feedback != "touch" && s->feedback != "voice") {
    return t.Error(t.raw().get("feedback"), "feedback",
                   "unknown channel '" + s->feedback + "' (teleop, touch or voice)");
  }
  return Status::Ok();
}

Status ParseProtocol(Table& t, Protocol* p) {
  AIBO_RETURN_IF_ERROR(t.Get("rounds", &p->rounds));
  AIBO_RETURN_IF_ERROR(t.Get("repeat_from", &p->repeat_from));
  AIBO_RETURN_IF_ERROR(t.Get("dream", &p->dream));
  std::vector<double> starts;
  AIBO_RETURN_IF_ERROR(t.GetNumbers("round_start", &starts));
  for (double d : starts) p->round_start.push_back(static_cast<int>(d));
  if (p->rounds < 1) return t.Error(t.raw().get("rounds"), "rounds", "must be >= 1");
  AIBO_RETURN_IF_ERROR(t.Required("phase"));
  AIBO_RETURN_IF_ERROR(t.Each("phase", [&](Table& ph, int) -> Status {
    Phase phase;
    std::string kind;
    AIBO_RETURN_IF_ERROR(ph.Required("kind"));
    AIBO_RETURN_IF_ERROR(ph.Get("kind", &kind));
    if (kind == "teach")
      phase.kind = PhaseKind::kTeach;
    else if (kind == "online")
      phase.kind = PhaseKind::kOnline;
    else if (kind == "combined")
      phase.kind = PhaseKind::kCombined;
    else if (kind == "dream")
      phase.kind = PhaseKind::kDream;
    else if (kind == "evaluate")
      phase.kind = PhaseKind::kEvaluate;
    else
      return ph.Error(
          ph.raw().get("kind"), "kind",
          "unknown phase '" + kind + "' (teach, online, combined, dream, evaluate)");
    AIBO_RETURN_IF_ERROR(ph.Get("episodes", &phase.episodes));
    if (phase.kind == PhaseKind::kDream) {
      int64_t sweeps = 0;
      AIBO_RETURN_IF_ERROR(ph.Get("sweeps", &sweeps));
      // aibod's StartDreaming takes at most this many.
      if (sweeps < 0 || sweeps > 100000000) {
        return ph.Error(ph.raw().get("sweeps"), "sweeps", "must be in 0..100000000");
      }
      phase.dream.sweeps = static_cast<uint32_t>(sweeps);
      for (auto [key, field] : {std::pair{"rbf", &phase.dream.rbf},
                                std::pair{"model_replay", &phase.dream.model_replay},
                                std::pair{"fading_memory", &phase.dream.fading_memory}}) {
        bool v = false;
        if (!ph.Has(key)) {
          (void)ph.Node(key);
          continue;
        }
        AIBO_RETURN_IF_ERROR(ph.Get(key, &v));
        *field = v;
      }
      AIBO_RETURN_IF_ERROR(ph.GetNumbers("rbf_width", &phase.dream.rbf_width));
    } else if (phase.episodes < 1) {
      return ph.Error(ph.raw().get("episodes"), "episodes", "required, >= 1");
    }
    p->phases.push_back(phase);
    return Status::Ok();
  }));
  const int n = static_cast<int>(p->phases.size());
  if (std::count_if(p->phases.begin(), p->phases.end(), [](const Phase& ph) {
        return ph.kind == PhaseKind::kEvaluate;
      }) != 1) {
    return t.Error(t.raw().get("phase"), "phase", "exactly one evaluate phase is needed");
  }
  if (p->repeat_from < 1 || p->repeat_from > n) {
    return t.Error(t.raw().get("repeat_from"), "repeat_from",
                   "must name a phase, 1.." + std::to_string(n));
  }
  for (int s : p->round_start) {
    if (s < 1 || s > n) {
      return t.Error(t.raw().get("round_start"), "round_start",
                     "each entry must name a phase, 1.." + std::to_string(n));
    }
  }
  return Status::Ok();
}

Status ParseThesis(Table& t, ThesisResults* r) {
  AIBO_RETURN_IF_ERROR(t.GetNumbers("successes", &r->ours));
  AIBO_RETURN_IF_ERROR(t.GetNumbers("explorer", &r->explorer));
  AIBO_RETURN_IF_ERROR(t.Get("out_of", &r->out_of));
  if (r->out_of < 1) return t.Error(t.raw().get("out_of"), "out_of", "must be >= 1");
  return Status::Ok();
}

// Sets root[dotted path] = value for one "path=value" override. A numeric
// part after an array of tables picks its element, counting from 0
// ("protocol.phase.2.rbf=false", "world.ball.0.distance_mm=[400, 1400]").
// Returns the field it set as Table::Field names it ("protocol.phase[2].rbf").
StatusOr<std::string> ApplyOverride(toml::table* root, const Override& o) {
  const std::string& spec = o.key_value;
  const std::string flag = o.given_as();
  const size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0) {
    return InvalidArgumentError(flag + ": expected dotted.key=value");
  }
  const std::string path = spec.substr(0, eq);
  const std::string value = spec.substr(eq + 1);
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value);
  } catch (const toml::parse_error&) {
    parsed = toml::table{};
    parsed.insert("v", value);  // a bare word: a string
  }
  toml::table* at = root;
  std::string field;
  size_t start = 0;
  for (;;) {
    const size_t dot = path.find('.', start);
    const std::string key =
        path.substr(start, dot == std::string::npos ? dot : dot - start);
    if (key.empty()) return InvalidArgumentError(flag + ": empty key in path");
    field += (field.empty() ? "" : ".") + key;
    if (dot == std::string::npos) {
      at->insert_or_assign(key, *parsed.get("v"));
      return field;
    }
    toml::node* next = at->get(key);
    if (next == nullptr) {
      at->insert(key, toml::table{});
      next = at->get(key);
    }
    if (toml::array* list = next->as_array()) {
      // An array of tables: the next part is the element's index.
      start = dot + 1;
      const size_t end = path.find('.', start);
      const std::string index =
          path.substr(start, end == std::string::npos ? end : end - start);
      size_t i = 0;
      const bool numeric =
          !index.empty() && index.find_first_not_of("0123456789") == std::string::npos;
      if (numeric) i = std::stoul(index);
      if (!numeric || end == std::string::npos || i >= list->size() ||
          !list->get(i)->is_table()) {
        return InvalidArgumentError(flag + ": '" + key + "' has " +
                                    std::to_string(list->size()) + " tables; expected " +
                                    key + ".<0.." + std::to_string(list->size()) +
                                    ">.<key>");
      }
      at = list->get(i)->as_table();
      field += "[" + std::to_string(i) + "]";
      start = end + 1;
      continue;
    }
    if (!next->is_table()) {
      return InvalidArgumentError(flag + ": '" + key + "' is not a table");
    }
    at = next->as_table();
    start = dot + 1;
  }
}

}  // namespace

std::string_view PhaseKindName(PhaseKind kind) {
  switch (kind) {
    case PhaseKind::kTeach:
      return "teach";
    case PhaseKind::kOnline:
      return "online";
    case PhaseKind::kCombined:
      return "combined";
    case PhaseKind::kDream:
      return "dream";
    case PhaseKind::kEvaluate:
      return "evaluate";
  }
  return "teach";
}

std::string PhaseField(size_t index, PhaseKind kind) {
  return "protocol.phase[" + std::to_string(index) + "] (" +
         std::string(PhaseKindName(kind)) + ")";
}

int Protocol::StartOf(int round) const {
  if (round >= 1 && round <= static_cast<int>(round_start.size())) {
    return round_start[round - 1] - 1;
  }
  return round <= 1 ? 0 : repeat_from - 1;
}

int Protocol::evaluation_episodes() const {
  for (const Phase& p : phases) {
    if (p.kind == PhaseKind::kEvaluate) return p.episodes;
  }
  return 0;
}

std::string Override::given_as() const {
  return flag.empty() ? "--set " + key_value : flag;
}

StatusOr<Scenario> ParseScenario(std::string_view text, std::string_view origin,
                                 const std::vector<Override>& overrides) {
  toml::table root;
  try {
    root = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    std::ostringstream m;
    m << origin << ":" << e.source().begin.line << ": " << e.description();
    return InvalidArgumentError(m.str());
  }
  Source source{std::string(origin), {}};
  for (const Override& o : overrides) {
    AIBO_ASSIGN_OR_RETURN(const std::string field, ApplyOverride(&root, o));
    source.given_as[field] = o.given_as();
  }
  Scenario s;
  s.origin = std::string(origin);
  Table t(root, source, "");
  AIBO_RETURN_IF_ERROR(t.Required("name"));
  AIBO_RETURN_IF_ERROR(t.Get("name", &s.name));
  if (s.name.empty() || s.name.find_first_of("/ \\") != std::string::npos) {
    return t.Error(root.get("name"), "name", "must be a non-empty file name part");
  }
  AIBO_RETURN_IF_ERROR(t.Get("title", &s.title));
  if (s.title.empty()) s.title = s.name;
  AIBO_RETURN_IF_ERROR(
      t.Sub("learner", true, [&](Table& l) { return ParseLearner(l, &s); }));
  AIBO_RETURN_IF_ERROR(
      t.Sub("world", false, [&](Table& w) { return ParseWorld(w, &s.world); }));
  AIBO_RETURN_IF_ERROR(t.Sub("behaviour", true,
                             [&](Table& b) { return ParseBehaviour(b, &s.behaviour); }));
  AIBO_RETURN_IF_ERROR(
      t.Sub("teacher", false, [&](Table& x) { return ParseTeacher(x, &s.teacher); }));
  AIBO_RETURN_IF_ERROR(
      t.Sub("protocol", true, [&](Table& p) { return ParseProtocol(p, &s.protocol); }));
  AIBO_RETURN_IF_ERROR(
      t.Sub("thesis", false, [&](Table& x) { return ParseThesis(x, &s.thesis); }));
  AIBO_RETURN_IF_ERROR(t.Finish());
  // At "max" the world waits for the person's judgement (lockstep), so a delay
  // could never make feedback late: refuse it rather than measure nothing.
  if (s.world.speed == 0 && s.teacher.feedback_delay_ms > 0) {
    return t.Error(root.at_path("teacher.feedback_delay_ms").node(),
                   "teacher.feedback_delay_ms",
                   "a delay needs a finite world.speed, and the scenario runs at "
                   "\"max\", where the world waits for every judgement, so a delay "
                   "cannot make feedback late; give a speed too, e.g. --set "
                   "world.speed=25");
  }
  s.learner_toml = LearnerToml(*root.get_as<toml::table>("learner"), s.teacher);
  // Every action a rule wants must be one the learner may choose.
  for (const Rule& r : s.behaviour.rules) {
    std::vector<int> wanted = r.sequence;
    wanted.insert(wanted.end(), r.loop.begin(), r.loop.end());
    wanted.insert(wanted.end(), r.then.begin(), r.then.end());
    if (r.hold >= 0) wanted.push_back(r.hold);
    for (int a : wanted) {
      if (std::find(s.actions.begin(), s.actions.end(), a) == s.actions.end()) {
        return InvalidArgumentError(std::string(origin) + ":" + std::to_string(r.line) +
                                    ": behaviour rule '" + r.name + "': action '" +
                                    learning::ActionNameForId(a) +
                                    "' is not in learner.actions");
      }
    }
  }
  return s;
}

StatusOr<Scenario> LoadScenario(const std::string& path,
                                const std::vector<Override>& overrides) {
  std::ifstream in(path);
  if (!in) return NotFoundError("scenario: cannot read '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  return ParseScenario(text.str(), path, overrides);
}

}  // namespace aibo::teacher
