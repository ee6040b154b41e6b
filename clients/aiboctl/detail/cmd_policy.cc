// aiboctl policy, why: the learnt policy in a state given by --state and
// --memory, or by --state-key.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "aibo/v1/policy.grpc.pb.h"
#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/output.h"

namespace aibo::aiboctl::detail {
namespace {

using nlohmann::json;

std::vector<std::string> SplitComma(const std::string& text) {
  std::vector<std::string> parts;
  std::string cur;
  std::istringstream in(text);
  while (std::getline(in, cur, ',')) {
    if (!cur.empty()) parts.push_back(cur);
  }
  return parts;
}

// The whole of `t` as an integer of T's type; false when it is not one.
template <typename T>
bool ParseInt(std::string_view t, T* v) {
  auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), *v);
  return ec == std::errc() && p == t.data() + t.size();
}

// "Pink_Ball=1,Distance=400" -> sensors; "sit_down,3" -> action ids (names
// resolved through the action list in `known`).
// INVALID_ARGUMENT saying what to write instead when a part does not parse.
Status FillState(const Settings& set, const v1::PolicyAnswer& known, v1::StateQuery* q) {
  for (const std::string& kv : SplitComma(set.state)) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == kv.size()) {
      return InvalidArgumentError("--state: '" + kv +
                                  "' is not NAME=VALUE; write e.g. "
                                  "--state Pink_Ball=1,Distance=400");
    }
    auto* sv = q->add_sensors();
    sv->set_name(kv.substr(0, eq));
    const std::string value = kv.substr(eq + 1);
    int64_t i = 0;
    char* end = nullptr;
    if (ParseInt(value, &i)) {
      sv->set_raw(i);
    } else if (double d = std::strtod(value.c_str(), &end);
               end == value.c_str() + value.size() && std::isfinite(d)) {
      sv->set_real(d);
    } else {
      return InvalidArgumentError("--state: the value of " + sv->name() + " ('" + value +
                                  "') is not a finite number");
    }
  }
  for (const std::string& a : SplitComma(set.memory)) {
    int64_t id = 0;
    if (ParseInt(a, &id)) {
      q->add_memory(static_cast<int32_t>(id));
      continue;
    }
    bool found = false;
    std::string names;
    for (const auto& av : known.actions()) {
      if (av.action().name() == a) {
        q->add_memory(av.action().id());
        found = true;
        break;
      }
      names += (names.empty() ? "" : ", ") + av.action().name();
    }
    if (!found) {
      return InvalidArgumentError("--memory: unknown action '" + a +
                                  "'; known actions: " + names);
    }
  }
  return Status::Ok();
}

bool NeedsActionNames(const Settings& set) {
  for (const std::string& a : SplitComma(set.memory)) {
    int64_t id = 0;
    if (!ParseInt(a, &id)) return true;
  }
  return false;
}

CommandResult QueryPolicy(Session& s, v1::PolicyAnswer* answer) {
  auto stub = v1::Policy::NewStub(s.channel());
  v1::PolicyQuery query;
  const Settings& set = s.settings();
  if (!set.key.empty()) {
    uint64_t key = 0;
    if (!ParseInt(set.key, &key)) {
      return InvalidArgumentError("--state-key: '" + set.key +
                                  "' is not a state key (a whole number >= 0, as "
                                  "`rewards list` prints it)");
    }
    query.set_state_key(key);
  } else if (!set.state.empty() || !set.memory.empty()) {
    v1::PolicyAnswer known;
    if (NeedsActionNames(set)) {
      // The action list comes with any answer; ask for the state without memory.
      Settings sensors_only = set;
      sensors_only.memory.clear();
      v1::PolicyQuery first;
      if (!set.state.empty()) {
        AIBO_RETURN_IF_ERROR(FillState(sensors_only, known, first.mutable_state()));
      }
      grpc::ClientContext ctx;
      s.Prepare(&ctx);
      grpc::Status st = stub->Query(&ctx, first, &known);
      if (!st.ok()) return s.Fail(st);
    }
    AIBO_RETURN_IF_ERROR(FillState(set, known, query.mutable_state()));
  }
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  grpc::Status st = stub->Query(&ctx, query, answer);
  if (!st.ok()) return s.Fail(st);
  return kExitOk;
}

std::string ActionName(const v1::PolicyAnswer& a, int id) {
  for (const auto& av : a.actions()) {
    if (av.action().id() == id) return av.action().name();
  }
  return std::to_string(id);
}

}  // namespace

CommandResult CmdPolicy(Session& s) {
  v1::PolicyAnswer a;
  CommandResult queried = QueryPolicy(s, &a);
  if (!queried.ok() || *queried != kExitOk) return queried;
  if (s.is_json()) {
    json actions = json::array();
    for (const auto& av : a.actions()) {
      actions.push_back({{"id", av.action().id()},
                         {"name", av.action().name()},
                         {"q", av.q()},
                         {"probability", av.probability()}});
    }
    json memory = json::array();
    for (int id : a.memory()) memory.push_back({{"id", id}, {"name", ActionName(a, id)}});
    json rewards = json::array();
    for (const auto& e : a.rewards()) rewards.push_back(EntryJson(e));
    s.Emit({{"state", Key(a.state())},
            {"visited", a.visited()},
            {"bins", std::vector<int>(a.bins().begin(), a.bins().end())},
            {"memory", memory},
            {"actions", actions},
            {"greedy", ActionJson(a.greedy())},
            {"rewards", rewards}});
    return kExitOk;
  }
  std::ostream& o = s.out();
  o << "state " << a.state() << (a.visited() ? " (visited)" : " (not visited yet)")
    << "  bins [";
  for (int i = 0; i < a.bins_size(); ++i) o << (i ? " " : "") << a.bins(i);
  o << "]  memory [";
  for (int i = 0; i < a.memory_size(); ++i) {
    o << (i ? " " : "") << ActionName(a, a.memory(i));
  }
  o << "]\n";
  o << "  " << std::left << std::setw(4) << "id" << std::setw(20) << "action"
    << std::right << std::setw(10) << "q" << std::setw(8) << "p" << '\n';
  for (const auto& av : a.actions()) {
    o << (av.action().id() == a.greedy().id() ? "* " : "  ") << std::left << std::setw(4)
      << av.action().id() << std::setw(20) << av.action().name() << std::right
      << std::fixed << std::setprecision(4) << std::setw(10) << av.q() << std::setw(8)
      << av.probability() << '\n';
  }
  o << "greedy: " << a.greedy().name() << '\n';
  if (a.rewards_size() > 0) {
    o << "reward states here:\n";
    for (const auto& e : a.rewards()) PrintEntryText(o << "  ", e);
  }
  return kExitOk;
}

CommandResult CmdWhy(Session& s) {
  v1::PolicyAnswer a;
  CommandResult queried = QueryPolicy(s, &a);
  if (!queried.ok() || *queried != kExitOk) return queried;
  if (s.is_json()) {
    s.Emit({{"state", Key(a.state())},
            {"visited", a.visited()},
            {"greedy", ActionJson(a.greedy())},
            {"explanation", a.explanation()}});
  } else {
    s.out() << a.explanation();
    if (a.explanation().empty() || a.explanation().back() != '\n') s.out() << '\n';
  }
  return kExitOk;
}

}  // namespace aibo::aiboctl::detail
