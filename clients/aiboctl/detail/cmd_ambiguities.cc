// aiboctl why --ambiguous: the states the person judged both ways, and the
// sensor that differed (Policy.ListAmbiguities).
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "aibo/v1/policy.grpc.pb.h"
#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/output.h"

namespace aibo::aiboctl::detail {
namespace {

using nlohmann::json;

std::string_view OrderName(v1::SensorSeparation::Order o) {
  switch (o) {
    case v1::SensorSeparation::ORDER_PRAISED_BELOW:
      return "praised_below";
    case v1::SensorSeparation::ORDER_PRAISED_ABOVE:
      return "praised_above";
    default:
      return "none";
  }
}

std::string Names(const google::protobuf::RepeatedPtrField<v1::Action>& actions) {
  if (actions.empty()) return "(no action)";
  std::string out;
  for (const v1::Action& a : actions) out += (out.empty() ? "" : ", ") + a.name();
  return out;
}

json HistoryJson(const v1::JudgedHistory& h) {
  json actions = json::array();
  for (const v1::Action& a : h.actions()) actions.push_back(ActionJson(a));
  return {{"episode", h.episode()}, {"actions", actions}};
}

std::string SensorLabel(const v1::SensorSeparation& s) {
  return s.sensor() + (s.previous_frame() ? " (before)" : "");
}

std::string Range(double lo, double hi) {
  std::ostringstream o;
  o << lo;
  if (hi != lo) o << ".." << hi;
  return o.str();
}

json AmbiguityJson(const v1::Ambiguity& a) {
  json memory = json::array();
  for (const v1::Action& m : a.memory()) memory.push_back(ActionJson(m));
  json sensors = json::array();
  for (const v1::SensorSeparation& s : a.sensors()) {
    json j = {{"sensor", s.sensor()},
              {"previous_frame", s.previous_frame()},
              {"praised", {{"min", s.praised_min()}, {"max", s.praised_max()}}},
              {"scolded", {{"min", s.scolded_min()}, {"max", s.scolded_max()}}},
              {"order", OrderName(s.order())}};
    if (s.order() != v1::SensorSeparation::ORDER_NONE) {
      j["edge"] = s.edge();
      j["margin"] = s.margin();
    }
    sensors.push_back(std::move(j));
  }
  json best = nullptr;
  if (!a.best_sensor().empty()) {
    best = {{"sensor", a.best_sensor()},
            {"previous_frame", a.best_previous_frame()},
            {"edge", a.suggested_edge()}};
  }
  return {{"entry", EntryJson(a.entry())},
          {"bins", std::vector<int>(a.bins().begin(), a.bins().end())},
          {"memory", memory},
          {"praised", a.praised()},
          {"scolded", a.scolded()},
          {"praised_history", HistoryJson(a.praised_history())},
          {"scolded_history", HistoryJson(a.scolded_history())},
          {"sensors", sensors},
          {"best", best},
          {"explanation", a.explanation()}};
}

void PrintAmbiguity(std::ostream& o, const v1::Ambiguity& a) {
  const v1::RewardEntry& e = a.entry();
  o << "ambiguous: reward entry " << e.id() << " (" << KindName(e.kind()) << "), state "
    << e.state();
  if (a.bins_size() > 0) {
    o << " [";
    for (int i = 0; i < a.bins_size() && i < a.sensors_size(); ++i) {
      o << (i ? ", " : "") << a.sensors(i).sensor() << " bin " << a.bins(i);
    }
    o << "; memory " << (a.memory().empty() ? "empty" : Names(a.memory())) << "]";
  }
  o << '\n';
  if (e.keyed_on_transition()) {
    o << "  reached from state " << e.previous_state() << " by action " << e.action_id()
      << '\n';
  }
  o << "  praised " << a.praised() << "x after: " << Names(a.praised_history().actions())
    << " (e.g. episode " << a.praised_history().episode() << ")\n";
  o << "  scolded " << a.scolded() << "x after: " << Names(a.scolded_history().actions())
    << " (e.g. episode " << a.scolded_history().episode() << ")\n";
  o << "  " << std::left << std::setw(20) << "sensor" << std::setw(16) << "praised"
    << std::setw(16) << "scolded"
    << "separates\n";
  for (const v1::SensorSeparation& s : a.sensors()) {
    o << "  " << std::setw(20) << SensorLabel(s) << std::setw(16)
      << Range(s.praised_min(), s.praised_max()) << std::setw(16)
      << Range(s.scolded_min(), s.scolded_max());
    if (s.order() == v1::SensorSeparation::ORDER_NONE) {
      o << "no\n";
    } else {
      o << (s.order() == v1::SensorSeparation::ORDER_PRAISED_BELOW ? "praised below"
                                                                   : "praised above")
        << ", edge " << s.edge() << '\n';
    }
  }
  o << std::right;
  if (a.best_sensor().empty()) {
    o << "  => no sensor separates them: the difference is in something the sensors "
         "do not see, or the judgements were inconsistent\n";
  } else {
    o << "  => " << a.best_sensor()
      << (a.best_previous_frame() ? " (the frame before)" : "")
      << " differed: a bin edge at " << a.suggested_edge() << " would tell them apart\n";
  }
}

}  // namespace

CommandResult CmdWhyAmbiguous(Session& s) {
  const Settings& set = s.settings();
  if (!set.state.empty() || !set.memory.empty()) {
    return InvalidArgumentError(
        "why --ambiguous lists every state judged both ways; it takes no --state or "
        "--memory");
  }
  v1::ListAmbiguitiesReply r;
  if (!s.Call(&v1::Policy::Stub::ListAmbiguities, v1::ListAmbiguitiesRequest(), &r))
    return kExitServerError;
  if (s.is_json()) {
    json list = json::array();
    for (const v1::Ambiguity& a : r.ambiguities()) list.push_back(AmbiguityJson(a));
    s.Emit({{"ambiguities", list},
            {"judgements", r.judgements()},
            {"skipped", r.skipped()}});
    return kExitOk;
  }
  std::ostream& o = s.out();
  if (r.ambiguities_size() == 0) {
    o << "no ambiguous states (" << r.judgements() << " judgements read)\n";
  }
  for (int i = 0; i < r.ambiguities_size(); ++i) {
    if (i > 0) o << '\n';
    PrintAmbiguity(o, r.ambiguities(i));
  }
  if (r.skipped() > 0) {
    o << r.skipped()
      << " judgements were made under another configuration and not read\n";
  }
  return kExitOk;
}

}  // namespace aibo::aiboctl::detail
