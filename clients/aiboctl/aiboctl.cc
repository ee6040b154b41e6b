#include "clients/aiboctl/aiboctl.h"

#include <google/protobuf/util/json_util.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <future>
#include <iomanip>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>
#include <utility>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "aibo/v1/policy.grpc.pb.h"
#include "clients/aiboctl/detail/output.h"
#include "clients/aiboctl/detail/session.h"
#include "clients/aiboctl/detail/settings.h"
#include "common/status.h"

namespace aibo::aiboctl {
namespace {

namespace v1 = aibo::v1;
using detail::ActionJson;
using detail::DrawProgress;
using detail::EntryJson;
using detail::EpisodeJson;
using detail::kDefaultAddr;
using detail::Key;
using detail::KindName;
using detail::kModes;
using detail::OutcomeName;
using detail::PrintEntryText;
using detail::Session;
using detail::Settings;
using nlohmann::json;

// How a command ends: kExitOk, or kExitServerError once the failure is written
// to err. A non-ok Status is a usage problem found after parsing (a file that
// cannot be read, a --state that does not parse), which Run() reports as exit 2.
using CommandResult = StatusOr<ExitCode>;

// --- status, mode, health ---

CommandResult CmdStatus(Session& s) {
  auto stub = v1::Control::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::StatusReply r;
  grpc::Status st = stub->GetStatus(&ctx, v1::GetStatusRequest(), &r);
  if (!st.ok()) return s.Fail(st);
  if (s.is_json()) {
    s.Emit({{"mode", r.mode()},
            {"robot",
             {{"linked", r.robot_linked()},
              {"lost", r.robot_lost()},
              {"peer", r.robot_peer()}}},
            {"episode", r.episode()},
            {"step", r.step()},
            {"steps_total", r.steps_total()},
            {"table_states", r.table_states()},
            {"reward_entries",
             {{"remote_control", r.remote_control_entries()},
              {"positive_final", r.positive_final_entries()},
              {"negative_final", r.negative_final_entries()}}},
            {"store_health", r.store_health()},
            {"teleop_holder", r.teleop_holder()},
            {"uptime_s", r.uptime_s()},
            {"fingerprint", Key(r.fingerprint())}});
    return kExitOk;
  }
  std::ostream& o = s.out();
  auto row = [&o](std::string_view k) -> std::ostream& {
    return o << std::left << std::setw(15) << k;
  };
  row("mode") << r.mode() << '\n';
  row("robot") << (r.robot_linked() ? "linked" : "not linked")
               << (r.robot_lost() ? ", lost" : "")
               << (r.robot_peer().empty() ? "" : " (" + r.robot_peer() + ")") << '\n';
  row("episode") << r.episode() << " (step " << r.step() << ")\n";
  row("steps total") << r.steps_total() << '\n';
  row("table states") << r.table_states() << '\n';
  row("reward states") << "remote control " << r.remote_control_entries()
                       << ", positive final " << r.positive_final_entries()
                       << ", negative final " << r.negative_final_entries() << '\n';
  row("store") << r.store_health() << '\n';
  row("teleop") << (r.teleop_holder().empty() ? "(free)" : r.teleop_holder()) << '\n';
  row("uptime") << std::fixed << std::setprecision(1) << r.uptime_s() << " s\n";
  row("fingerprint") << std::hex << r.fingerprint() << std::dec << '\n';
  return kExitOk;
}

CommandResult CmdModeGet(Session& s) {
  auto stub = v1::Control::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::ModeReply r;
  grpc::Status st = stub->GetMode(&ctx, v1::GetModeRequest(), &r);
  if (!st.ok()) return s.Fail(st);
  if (s.is_json()) {
    s.Emit({{"mode", r.mode()}});
  } else {
    s.out() << r.mode() << '\n';
  }
  return kExitOk;
}

CommandResult CmdModeSet(Session& s) {
  auto stub = v1::Control::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::SetModeRequest req;
  req.set_mode(s.settings().mode);
  v1::ModeReply r;
  grpc::Status st = stub->SetMode(&ctx, req, &r);
  if (!st.ok()) return s.Fail(st);
  if (s.is_json()) {
    s.Emit({{"mode", r.mode()}, {"previous", r.previous()}});
  } else {
    s.out() << r.mode() << " (was " << r.previous() << ")\n";
  }
  return kExitOk;
}

std::string_view HealthName(int status) {
  switch (status) {
    case 1:
      return "SERVING";
    case 2:
      return "NOT_SERVING";
    case 3:
      return "SERVICE_UNKNOWN";
    default:
      return "UNKNOWN";
  }
}

// grpc.health.v1.Health/Check through the generic stub: the request and reply
// are one-field messages, encoded here rather than generating health.proto.
CommandResult CmdHealth(Session& s) {
  const std::string& service = s.settings().service;
  std::string bytes;
  if (!service.empty()) {
    bytes.push_back(0x0a);  // field 1, length-delimited
    for (size_t n = service.size();; n >>= 7) {
      if (n < 0x80) {
        bytes.push_back(static_cast<char>(n));
        break;
      }
      bytes.push_back(static_cast<char>((n & 0x7f) | 0x80));
    }
    bytes += service;
  }
  grpc::Slice slice(bytes);
  grpc::ByteBuffer request(&slice, 1);
  grpc::ByteBuffer reply;
  grpc::GenericStub stub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  std::promise<grpc::Status> done;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request,
                 &reply, [&done](grpc::Status st) { done.set_value(std::move(st)); });
  grpc::Status st = done.get_future().get();
  if (!st.ok()) return s.Fail(st);
  std::vector<grpc::Slice> slices;
  std::string data;
  if (reply.Valid() && reply.Dump(&slices).ok()) {
    for (const auto& sl : slices) {
      data.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
    }
  }
  int status = 0;  // absent field: UNKNOWN
  for (size_t i = 0; i + 1 < data.size(); ++i) {
    if (data[i] == 0x08) {
      status = static_cast<unsigned char>(data[i + 1]) & 0x7f;
      break;
    }
  }
  const std::string_view name = HealthName(status);
  if (s.is_json()) {
    s.Emit({{"service", service}, {"status", name}});
  } else {
    s.out() << name << '\n';
  }
  if (status != 1) {
    s.err() << "aiboctl health: aibod at " << s.settings().addr << " reports " << name
            << (service.empty() ? "" : " for service '" + service + "'")
            << "; it may be starting or stopping, see its log.\n";
    return kExitServerError;
  }
  return kExitOk;
}

// --- policy, why ---

std::vector<std::string> SplitComma(const std::string& text) {
  std::vector<std::string> parts;
  std::string cur;
  std::istringstream in(text);
  while (std::getline(in, cur, ',')) {
    if (!cur.empty()) parts.push_back(cur);
  }
  return parts;
}

bool ParseInt(std::string_view t, int64_t* v) {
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
  if (!set.state.empty() || !set.memory.empty()) {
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

// --- rewards, episodes ---

CommandResult CmdRewardsList(Session& s) {
  auto stub = v1::Policy::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::ListRewardEntriesReply r;
  grpc::Status st = stub->ListRewardEntries(&ctx, v1::ListRewardEntriesRequest(), &r);
  if (!st.ok()) return s.Fail(st);
  if (s.is_json()) {
    json entries = json::array();
    for (const auto& e : r.entries()) entries.push_back(EntryJson(e));
    s.Emit({{"entries", entries}});
    return kExitOk;
  }
  if (r.entries_size() == 0) s.err() << "aiboctl rewards list: no reward states yet\n";
  for (const auto& e : r.entries()) PrintEntryText(s.out(), e);
  return kExitOk;
}

CommandResult CmdRewardsDelete(Session& s) {
  auto stub = v1::Policy::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::DeleteRewardEntryRequest req;
  req.set_id(s.settings().id);
  v1::DeleteRewardEntryReply r;
  grpc::Status st = stub->DeleteRewardEntry(&ctx, req, &r);
  if (!st.ok()) return s.Fail(st);
  if (s.is_json()) {
    s.Emit({{"deleted", s.settings().id}});
  } else {
    s.out() << "deleted reward state " << s.settings().id << '\n';
  }
  return kExitOk;
}

CommandResult CmdEpisodesList(Session& s) {
  auto stub = v1::Policy::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::ListEpisodesReply r;
  grpc::Status st = stub->ListEpisodes(&ctx, v1::ListEpisodesRequest(), &r);
  if (!st.ok()) return s.Fail(st);
  if (s.is_json()) {
    json list = json::array();
    for (const auto& e : r.episodes()) list.push_back(EpisodeJson(e));
    s.Emit({{"episodes", list}});
    return kExitOk;
  }
  for (const auto& e : r.episodes()) {
    s.out() << std::left << std::setw(8) << e.id() << std::setw(8) << e.steps()
            << OutcomeName(e.outcome()) << '\n';
  }
  return kExitOk;
}

CommandResult CmdEpisodesShow(Session& s) {
  auto stub = v1::Policy::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::GetEpisodeRequest req;
  req.set_id(s.settings().id);
  v1::Episode r;
  grpc::Status st = stub->GetEpisode(&ctx, req, &r);
  if (!st.ok()) return s.Fail(st);
  if (s.is_json()) {
    s.Emit(EpisodeJson(r.summary()));
  } else {
    s.out() << "episode " << r.summary().id() << ": " << r.summary().steps() << " steps, "
            << OutcomeName(r.summary().outcome()) << '\n';
  }
  return kExitOk;
}

CommandResult CmdEpisodesDelete(Session& s) {
  auto stub = v1::Policy::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::DeleteEpisodeRequest req;
  req.set_id(s.settings().id);
  v1::DeleteEpisodeReply r;
  grpc::Status st = stub->DeleteEpisode(&ctx, req, &r);
  if (!st.ok()) return s.Fail(st);
  if (s.is_json()) {
    s.Emit({{"deleted", s.settings().id}});
  } else {
    s.out() << "deleted episode " << s.settings().id << '\n';
  }
  return kExitOk;
}

// --- params, snapshot ---

void PrintParams(Session& s, const v1::LearnerParams& p) {
  if (s.is_json()) {
    json sensors = json::array();
    for (const auto& d : p.sensors()) {
      sensors.push_back({{"name", d.name()},
                         {"kind", d.kind()},
                         {"bins", d.bins()},
                         {"description", d.description()}});
    }
    s.Emit({{"alpha", p.alpha()},
            {"gamma", p.gamma()},
            {"lambda", p.lambda()},
            {"beta", p.beta()},
            {"remote_control_reward", p.remote_control_reward()},
            {"memory_length", p.memory_length()},
            {"sensors", sensors}});
    return;
  }
  std::ostream& o = s.out();
  auto row = [&o](std::string_view k) -> std::ostream& {
    return o << std::left << std::setw(24) << k;
  };
  row("alpha") << p.alpha() << '\n';
  row("gamma") << p.gamma() << '\n';
  row("lambda") << p.lambda() << '\n';
  row("beta") << p.beta() << '\n';
  row("remote_control_reward") << p.remote_control_reward() << '\n';
  row("memory_length") << p.memory_length() << '\n';
  for (const auto& d : p.sensors()) {
    o << "sensor " << d.name() << ": " << d.kind() << ", " << d.bins() << " bins"
      << (d.description().empty() ? "" : " (" + d.description() + ")") << '\n';
  }
}

CommandResult CmdParamsGet(Session& s) {
  auto stub = v1::Control::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::LearnerParams p;
  grpc::Status st = stub->GetParams(&ctx, v1::GetParamsRequest(), &p);
  if (!st.ok()) return s.Fail(st);
  PrintParams(s, p);
  return kExitOk;
}

struct ParamsGiven {
  CLI::Option *alpha, *gamma, *lambda, *beta, *r_rc, *memory_length;
};

CommandResult CmdParamsSet(Session& s, const ParamsGiven& given) {
  const Settings& set = s.settings();
  v1::SetParamsRequest req;
  auto* p = req.mutable_params();
  if (given.alpha->count() > 0) p->set_alpha(set.alpha);
  if (given.gamma->count() > 0) p->set_gamma(set.gamma);
  if (given.lambda->count() > 0) p->set_lambda(set.lambda);
  if (given.beta->count() > 0) p->set_beta(set.beta);
  if (given.r_rc->count() > 0) p->set_remote_control_reward(set.r_rc);
  if (given.memory_length->count() > 0) p->set_memory_length(set.memory_length);
  req.set_reset_table(set.reset_table);
  if (p->ByteSizeLong() == 0 && !set.reset_table) {
    return InvalidArgumentError(
        "params set: nothing to set; give at least one of --alpha, "
        "--gamma, --lambda, --beta, --r-rc, --memory-length, "
        "--reset-table");
  }
  auto stub = v1::Control::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::LearnerParams reply;
  grpc::Status st = stub->SetParams(&ctx, req, &reply);
  if (!st.ok()) return s.Fail(st);
  PrintParams(s, reply);
  return kExitOk;
}

CommandResult CmdSnapshot(Session& s) {
  auto stub = v1::Control::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::SnapshotReply r;
  grpc::Status st = stub->Snapshot(&ctx, v1::SnapshotRequest(), &r);
  if (!st.ok()) return s.Fail(st);
  if (s.is_json()) {
    s.Emit({{"snapshot_id", r.snapshot_id()}, {"bytes", r.bytes()}});
  } else {
    s.out() << "snapshot " << r.snapshot_id() << " (" << r.bytes() << " bytes)\n";
  }
  return kExitOk;
}

// --- dreaming ---

nlohmann::json DreamJson(const v1::DreamProgress& p) {
  return {{"dream_id", p.dream_id()},       {"phase", p.phase()},
          {"done", p.done()},               {"installed", p.installed()},
          {"sweep", p.sweep()},             {"fraction", p.fraction()},
          {"episodes", p.episodes()},       {"transitions", p.transitions()},
          {"episodes_done", p.episodes_done()},
          {"episodes_total", p.episodes_total()},
          {"updates", p.updates()},         {"planning_updates", p.planning_updates()},
          {"max_change", p.max_change()},   {"eta_s", p.eta_s()},
          {"converged", p.converged()},     {"message", p.message()}};
}

CommandResult CmdDreamStart(Session& s) {
  if (!s.Connect()) return kExitServerError;
  auto stub = v1::Control::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx, s.settings().max_time_s);
  const Settings& o = s.settings();
  v1::StartDreamingRequest req;
  req.set_sweeps(o.sweeps);
  if (o.tolerance >= 0) req.set_tolerance(o.tolerance);
  if (!o.rbf.empty()) req.set_rbf(o.rbf == "on");
  if (!o.fading.empty()) req.set_fading_memory(o.fading == "on");
  if (!o.model_replay.empty()) req.set_model_replay(o.model_replay == "on");
  req.set_since_us(o.dream_since_us);
  for (const std::string& m : o.dream_modes) req.add_modes(m);
  for (const std::string& oc : o.dream_outcomes) {
    req.add_outcomes(oc == "success"   ? v1::OUTCOME_SUCCESS
                     : oc == "failure" ? v1::OUTCOME_FAILURE
                     : oc == "aborted" ? v1::OUTCOME_ABORTED
                                       : v1::OUTCOME_NONE);
  }
  auto reader = stub->StartDreaming(&ctx, req);
  v1::DreamProgress p;
  bool drew = false;
  while (reader->Read(&p)) {
    if (s.is_json()) {
      s.Emit(DreamJson(p));
    } else if (!p.done()) {
      std::ostringstream detail;
      detail << " pass " << p.sweep() << ", " << p.episodes() << " episodes, "
             << p.updates() << " updates, max change " << p.max_change();
      if (p.eta_s() > 0) detail << ", ETA " << static_cast<int>(p.eta_s() + 0.5) << " s";
      DrawProgress(s.err(), p.fraction(), detail.str());
      drew = true;
    }
  }
  if (drew) s.err() << '\n';
  grpc::Status st = reader->Finish();
  if (!st.ok()) return s.Fail(st, s.settings().max_time_s);
  if (!p.done()) {
    return s.Fail(grpc::Status(grpc::StatusCode::UNAVAILABLE,
                               "the progress stream ended before the dream did"));
  }
  if (!s.is_json()) {
    s.out() << "dream " << p.dream_id() << " " << p.phase() << ": " << p.episodes()
            << " episodes, " << p.transitions() << " transitions, " << p.sweep()
            << " passes" << (p.converged() ? " (converged)" : "") << ", " << p.updates()
            << " updates";
    if (p.planning_updates() > 0) s.out() << " + " << p.planning_updates() << " planning";
    s.out() << '\n';
    if (!p.message().empty()) s.out() << "  " << p.message() << '\n';
  }
  const bool ok = p.phase() == "installed" || p.phase() == "empty";
  if (!ok && !s.is_json()) s.err() << "aiboctl: dream " << p.phase() << '\n';
  return ok ? kExitOk : kExitServerError;
}

CommandResult CmdDreamCancel(Session& s) {
  auto stub = v1::Control::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx);
  v1::CancelDreamingReply r;
  grpc::Status st = stub->CancelDreaming(&ctx, v1::CancelDreamingRequest(), &r);
  if (!st.ok()) return s.Fail(st);
  if (s.is_json()) {
    s.Emit({{"cancelled", r.cancelled()}});
  } else {
    s.out() << (r.cancelled() ? "dreaming cancelled\n" : "no dream was running\n");
  }
  return kExitOk;
}

// Follows the Events stream until the dream ends (installed, empty, cancelled
// or failed) or the mode leaves offline.
CommandResult CmdDreamWatch(Session& s) {
  if (!s.Connect()) return kExitServerError;
  auto stub = v1::Events::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx, s.settings().max_time_s);
  v1::SubscribeRequest req;
  req.set_skip_frames(true);
  auto reader = stub->Subscribe(&ctx, req);
  v1::Event e;
  bool drew = false;
  bool finished = false;
  std::string ended = "finished";
  while (!finished && reader->Read(&e)) {
    if (e.has_dreaming()) {
      const v1::DreamingProgress& d = e.dreaming();
      if (s.is_json()) {
        s.Emit({{"dream_id", d.dream_id()}, {"phase", d.phase()},   {"done", d.done()},
                {"installed", d.installed()}, {"sweep", d.sweep()},  {"fraction", d.fraction()},
                {"updates", d.updates()},    {"max_change", d.max_change()}});
      } else if (!d.done()) {
        DrawProgress(s.err(), d.fraction(), " pass " + std::to_string(d.sweep()));
        drew = true;
      }
      if (d.done()) {
        ended = d.phase();
        finished = true;
      }
    } else if (e.has_mode() && e.mode().previous() == "offline") {
      ended = "stopped (mode is now " + e.mode().mode() + ")";
      finished = true;
    }
  }
  if (drew) s.err() << '\n';
  if (finished) {
    ctx.TryCancel();
    (void)reader->Finish();
    if (!s.is_json()) s.out() << "dreaming " << ended << '\n';
    return kExitOk;
  }
  grpc::Status st = reader->Finish();
  return s.Fail(st.ok() ? grpc::Status(grpc::StatusCode::UNAVAILABLE,
                                       "the event stream ended before dreaming did")
                        : st,
                s.settings().max_time_s);
}

// --- export, watch ---

CommandResult CmdExport(Session& s) {
  std::ofstream file;
  std::ostream* out = &s.out();
  if (!s.settings().file.empty()) {
    file.open(s.settings().file, std::ios::binary | std::ios::trunc);
    if (!file) {
      return InvalidArgumentError("export: cannot write '" + s.settings().file + "'");
    }
    out = &file;
  }
  if (!s.Connect()) return kExitServerError;
  auto stub = v1::Control::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx, s.settings().max_time_s);
  v1::ExportRequest req;
  req.set_format(s.settings().format);
  auto reader = stub->Export(&ctx, req);
  v1::ExportChunk chunk;
  uint64_t bytes = 0;
  while (reader->Read(&chunk)) {
    out->write(chunk.data().data(), static_cast<std::streamsize>(chunk.data().size()));
    bytes += chunk.data().size();
  }
  out->flush();
  grpc::Status st = reader->Finish();
  if (!st.ok()) return s.Fail(st, s.settings().max_time_s);
  if (!s.settings().file.empty()) {
    s.err() << "aiboctl export: wrote " << bytes << " bytes to " << s.settings().file
            << '\n';
  }
  return kExitOk;
}

std::string_view EventKind(const v1::Event& e) {
  switch (e.kind_case()) {
    case v1::Event::kFrame:
      return "frame";
    case v1::Event::kState:
      return "state";
    case v1::Event::kAction:
      return "action";
    case v1::Event::kReward:
      return "reward";
    case v1::Event::kMode:
      return "mode";
    case v1::Event::kEpisodeEnd:
      return "episode_end";
    case v1::Event::kDreaming:
      return "dreaming";
    case v1::Event::kFault:
      return "fault";
    case v1::Event::kLink:
      return "link";
    default:
      return "unknown";
  }
}

std::string EventText(const v1::Event& e) {
  const google::protobuf::Reflection* r = e.GetReflection();
  const google::protobuf::OneofDescriptor* oneof =
      e.GetDescriptor()->FindOneofByName("kind");
  const google::protobuf::FieldDescriptor* f = r->GetOneofFieldDescriptor(e, oneof);
  return f == nullptr ? "" : r->GetMessage(e, f).ShortDebugString();
}

CommandResult CmdWatch(Session& s) {
  if (!s.Connect()) return kExitServerError;
  auto stub = v1::Events::NewStub(s.channel());
  grpc::ClientContext ctx;
  s.Prepare(&ctx, s.settings().for_s);
  v1::SubscribeRequest req;
  req.set_skip_frames(!s.settings().with_frames);
  auto reader = stub->Subscribe(&ctx, req);
  google::protobuf::util::JsonPrintOptions jopt;
  jopt.preserve_proto_field_names = true;
  v1::Event e;
  uint64_t n = 0;
  const uint64_t limit = s.settings().count;
  while ((limit == 0 || n < limit) && reader->Read(&e)) {
    ++n;
    if (e.dropped_before() > 0) {
      s.err() << "aiboctl watch: " << e.dropped_before()
              << " events dropped (this client read too slowly)\n";
    }
    if (s.is_json()) {
      std::string line;
      (void)google::protobuf::util::MessageToJsonString(e, &line, jopt);
      s.out() << line << '\n';
    } else {
      s.out() << '#' << e.seq() << ' ' << EventKind(e) << ' ' << EventText(e) << '\n';
    }
    s.out().flush();
  }
  if (limit > 0 && n >= limit) {
    ctx.TryCancel();
    (void)reader->Finish();
    return kExitOk;
  }
  grpc::Status st = reader->Finish();
  // --for elapsing is how a bounded tail ends.
  if (st.ok() || (st.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED &&
                  s.settings().for_s > 0)) {
    return kExitOk;
  }
  return s.Fail(st, s.settings().for_s);
}

// --- the command line ---

struct Leaf {
  CLI::App* app;
  std::string name;  // "mode set"
  std::function<CommandResult(Session&)> run;
};

class Cli {
 public:
  Cli() : app_("aiboctl: control and inspect aibod, the AIBO learner daemon", "aiboctl") {
    Settings& s = settings_;
    app_.fallthrough();
    app_.require_subcommand(1);
    app_.set_help_all_flag("--help-all", "Print help for all subcommands");
    app_.add_option("--addr", s.addr,
                    "aibod's gRPC address host:port (env AIBO_ADDR; default " +
                        std::string(kDefaultAddr) + ")");
    app_.add_option("--token-file", s.token_file,
                    "File holding the bearer token (env AIBO_TOKEN_FILE)");
    app_.add_option("--timeout", s.timeout_s,
                    "Deadline in seconds for each call (streams: for connecting)")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    app_.add_option("-o,--output", s.output, "Output format: text or json")
        ->check(CLI::IsMember({"text", "json"}))
        ->capture_default_str();
    app_.add_flag("--tls", s.tls, "Connect with TLS (needed off loopback)");
    app_.add_option("--ca-file", s.ca_file, "PEM roots for --tls (default: system)");

    Add(app_.add_subcommand("status", "Mode, robot link, episode, table and store"),
        "status", CmdStatus);

    CLI::App* mode = app_.add_subcommand("mode", "Get or set the learner's mode");
    mode->require_subcommand(1);
    Add(mode->add_subcommand("get", "Print the current mode"), "mode get", CmdModeGet);
    CLI::App* mode_set = mode->add_subcommand("set", "Switch mode");
    mode_set->add_option("mode", s.mode, "idle | teach | online | combined | offline")
        ->required()
        ->check(CLI::IsMember(kModes));
    Add(mode_set, "mode set", CmdModeSet);

    auto state_options = [&s](CLI::App* a) {
      a->add_option("--state", s.state,
                    "Sensor values NAME=VALUE,... (default: the robot's current state)");
      a->add_option("--memory", s.memory,
                    "Short-term memory, newest first: action names or ids a,b,c");
    };
    CLI::App* policy = app_.add_subcommand(
        "policy", "Q-values, probabilities and greedy action for a state");
    state_options(policy);
    Add(policy, "policy", CmdPolicy);
    CLI::App* why =
        app_.add_subcommand("why", "Why the robot would act as it does in a state");
    state_options(why);
    Add(why, "why", CmdWhy);

    CLI::App* episodes = app_.add_subcommand("episodes", "Recorded episodes");
    episodes->require_subcommand(1);
    Add(episodes->add_subcommand("list", "List episodes"), "episodes list",
        CmdEpisodesList);
    Add(WithId(episodes->add_subcommand("show", "Show one episode"), "Episode id"),
        "episodes show", CmdEpisodesShow);
    Add(WithId(episodes->add_subcommand("delete", "Delete one episode"), "Episode id"),
        "episodes delete", CmdEpisodesDelete);

    CLI::App* rewards = app_.add_subcommand("rewards", "The learnt reward states");
    rewards->require_subcommand(1);
    Add(rewards->add_subcommand("list", "List reward states"), "rewards list",
        CmdRewardsList);
    Add(WithId(rewards->add_subcommand("delete", "Delete one reward state"),
               "Reward entry id"),
        "rewards delete", CmdRewardsDelete);

    CLI::App* dream = app_.add_subcommand("dream", "Offline replay (dreaming)");
    dream->require_subcommand(1);
    CLI::App* start = dream->add_subcommand("start", "Dream, showing progress");
    start->add_option("--sweeps", s.sweeps, "Pass limit (default: aibod's [dreaming])")
        ->check(CLI::PositiveNumber);
    start->add_option("--tolerance", s.tolerance,
                      "Stop when no Q-value changed more in a pass")
        ->check(CLI::NonNegativeNumber);
    start->add_option("--rbf", s.rbf, "RBF generalization over continuous sensors")
        ->check(CLI::IsMember({"on", "off"}));
    start->add_option("--fading", s.fading, "Fading short-term memory")
        ->check(CLI::IsMember({"on", "off"}));
    start->add_option("--model-replay", s.model_replay,
                      "Prioritized sweeping over the learnt model")
        ->check(CLI::IsMember({"on", "off"}));
    start->add_option("--outcome", s.dream_outcomes, "Only episodes with this outcome")
        ->check(CLI::IsMember({"success", "failure", "aborted", "none"}));
    start->add_option("--recorded-in", s.dream_modes,
                      "Only episodes recorded in this mode")
        ->check(CLI::IsMember({"teach", "online", "combined", "idle", "offline"}));
    start->add_option("--since-us", s.dream_since_us,
                      "Only episodes that ended at/after this time (microseconds since "
                      "the epoch)");
    MaxTime(start, 3600);
    Add(start, "dream start", CmdDreamStart);
    Add(dream->add_subcommand("cancel", "Stop dreaming"), "dream cancel", CmdDreamCancel);
    CLI::App* dwatch =
        dream->add_subcommand("watch", "Follow a dream another client started");
    MaxTime(dwatch, 3600);
    Add(dwatch, "dream watch", CmdDreamWatch);

    CLI::App* params = app_.add_subcommand("params", "Learning parameters");
    params->require_subcommand(1);
    Add(params->add_subcommand("get", "Print the parameters"), "params get",
        CmdParamsGet);
    CLI::App* pset = params->add_subcommand("set", "Change parameters");
    ParamsGiven given{
        pset->add_option("--alpha", s.alpha, "Learning rate"),
        pset->add_option("--gamma", s.gamma, "Discount"),
        pset->add_option("--lambda", s.lambda, "Trace decay"),
        pset->add_option("--beta", s.beta, "Softmax inverse temperature"),
        pset->add_option("--r-rc", s.r_rc, "Remote-control reward"),
        pset->add_option("--memory-length", s.memory_length, "Short-term memory 0-10"),
    };
    pset->add_flag("--reset-table", s.reset_table, "Start from an empty Q-table");
    Add(pset, "params set", [given](Session& x) { return CmdParamsSet(x, given); });

    Add(app_.add_subcommand("snapshot", "Write a Q-table snapshot now"), "snapshot",
        CmdSnapshot);

    CLI::App* exp = app_.add_subcommand("export", "Export the experience store");
    exp->add_option("--format", s.format, "jsonl or csv")
        ->check(CLI::IsMember({"jsonl", "csv"}))
        ->capture_default_str();
    exp->add_option("-f,--file", s.file, "Write here instead of stdout");
    MaxTime(exp, 600);
    Add(exp, "export", CmdExport);

    CLI::App* health = app_.add_subcommand("health", "grpc.health.v1 check");
    health->add_option("--service", s.service, "Service name (default: the server)");
    Add(health, "health", CmdHealth);

    CLI::App* watch = app_.add_subcommand("watch", "Live tail of aibod's events");
    watch->add_flag("--frames", s.with_frames, "Include sensor frames");
    watch->add_option("--for", s.for_s, "Stop after this many seconds (default: never)")
        ->check(CLI::NonNegativeNumber);
    watch->add_option("--count", s.count, "Stop after this many events");
    Add(watch, "watch", CmdWatch);

    CLI::App* completion = app_.add_subcommand("completion", "Print a shell completion");
    completion->add_option("shell", s.shell, "Only bash")
        ->check(CLI::IsMember({"bash"}))
        ->capture_default_str();
    completion_ = completion;
  }

  CLI::App& app() { return app_; }
  Settings& settings() { return settings_; }
  const std::vector<Leaf>& leaves() const { return leaves_; }
  CLI::App* completion() const { return completion_; }

 private:
  void Add(CLI::App* a, std::string name, std::function<CommandResult(Session&)> run) {
    leaves_.push_back({a, std::move(name), std::move(run)});
  }
  CLI::App* WithId(CLI::App* a, const std::string& what) {
    a->add_option("id", settings_.id, what)->required();
    return a;
  }
  void MaxTime(CLI::App* a, double seconds) {
    a->add_option("--max-time", settings_.max_time_s, "Deadline of the whole stream, s")
        ->check(CLI::PositiveNumber)
        ->default_val(seconds);
  }

  CLI::App app_;
  Settings settings_;
  std::vector<Leaf> leaves_;
  CLI::App* completion_ = nullptr;
};

// Opens the session (token, TLS roots) and runs the leaf's command in it.
CommandResult RunLeaf(const Leaf& leaf, const Settings& s, std::ostream& out,
                      std::ostream& err) {
  AIBO_ASSIGN_OR_RETURN(Session session, Session::Open(s, leaf.name, out, err));
  return leaf.run(session);
}

std::optional<std::string> ProcessEnv(const std::string& name) {
  const char* v = std::getenv(name.c_str());
  if (v == nullptr || *v == '\0') return std::nullopt;
  return std::string(v);
}

// Words completing after `path` ("" top level, "mode set", ...).
void CollectCompletion(const CLI::App* app, const std::string& path,
                       std::vector<std::string> inherited,
                       std::vector<std::pair<std::string, std::string>>* out) {
  std::vector<std::string> words;
  for (const CLI::App* sub : app->get_subcommands({})) words.push_back(sub->get_name());
  for (const CLI::Option* o : app->get_options()) {
    if (o->get_lnames().empty() && o->get_snames().empty()) continue;
    for (const auto& l : o->get_lnames()) inherited.push_back("--" + l);
  }
  std::sort(inherited.begin(), inherited.end());
  inherited.erase(std::unique(inherited.begin(), inherited.end()), inherited.end());
  if (path == "mode set") words.insert(words.end(), kModes.begin(), kModes.end());
  if (path == "completion") words.push_back("bash");
  words.insert(words.end(), inherited.begin(), inherited.end());
  std::string joined;
  for (const auto& w : words) joined += (joined.empty() ? "" : " ") + w;
  out->emplace_back(path, joined);
  for (const CLI::App* sub : app->get_subcommands({})) {
    CollectCompletion(sub, path.empty() ? sub->get_name() : path + " " + sub->get_name(),
                      inherited, out);
  }
}

}  // namespace

std::string BashCompletion() {
  Cli cli;
  std::vector<std::pair<std::string, std::string>> paths;
  CollectCompletion(&cli.app(), "", {}, &paths);
  std::ostringstream o;
  o << "# bash completion for aiboctl; generated by `aiboctl completion bash`.\n"
       "# Install: copy to /usr/share/bash-completion/completions/aiboctl\n"
       "_aiboctl() {\n"
       "  local cur prev path w i words\n"
       "  cur=\"${COMP_WORDS[COMP_CWORD]}\"\n"
       "  prev=\"${COMP_WORDS[COMP_CWORD-1]}\"\n"
       "  case \"$prev\" in\n"
       "    -o|--output) COMPREPLY=($(compgen -W \"text json\" -- \"$cur\")); return ;;\n"
       "    --format) COMPREPLY=($(compgen -W \"jsonl csv\" -- \"$cur\")); return ;;\n"
       "    --rbf|--fading|--model-replay) COMPREPLY=($(compgen -W \"on off\" -- "
       "\"$cur\")); return ;;\n"
       "    --outcome) COMPREPLY=($(compgen -W \"success failure aborted none\" -- "
       "\"$cur\")); return ;;\n"
       "    --recorded-in) COMPREPLY=($(compgen -W \"teach online combined idle offline\" "
       "-- \"$cur\")); return ;;\n"
       "    --token-file|--ca-file|-f|--file) COMPREPLY=($(compgen -f -- \"$cur\")); "
       "return ;;\n"
       "    --addr|--timeout|--state|--memory|--max-time|--for|--count|--sweeps|"
       "--service|--alpha|--gamma|--lambda|--beta|--r-rc|--memory-length|--tolerance|"
       "--since-us) return ;;\n"
       "  esac\n"
       "  path=\"\"\n"
       "  for ((i = 1; i < COMP_CWORD; i++)); do\n"
       "    w=\"${COMP_WORDS[i]}\"\n"
       "    case \"${path:+$path }$w\" in\n";
  std::string alternatives;
  for (const auto& [path, words] : paths) {
    if (path.empty()) continue;
    alternatives += (alternatives.empty() ? "" : "|") + ("\"" + path + "\"");
  }
  o << "      " << alternatives << ") path=\"${path:+$path }$w\" ;;\n"
    << "    esac\n"
       "  done\n"
       "  case \"$path\" in\n";
  for (const auto& [path, words] : paths) {
    o << "    \"" << path << "\") words=\"" << words << "\" ;;\n";
  }
  o << "  esac\n"
       "  COMPREPLY=($(compgen -W \"$words\" -- \"$cur\"))\n"
       "}\n"
       "complete -F _aiboctl aiboctl\n";
  return o.str();
}

int Run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
        const Options& options) {
  Cli cli;
  try {
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    cli.app().parse(reversed);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints help to `out` (exit 0) and errors to `err`.
    const int code = cli.app().exit(e, out, err);
    return code == 0 ? kExitOk : kExitUsage;
  }
  if (cli.completion()->parsed()) {
    out << BashCompletion();
    return kExitOk;
  }
  Settings& s = cli.settings();
  const auto env = options.getenv ? options.getenv : ProcessEnv;
  if (s.addr.empty()) s.addr = env("AIBO_ADDR").value_or(kDefaultAddr);
  if (s.token_file.empty()) s.token_file = env("AIBO_TOKEN_FILE").value_or("");
  for (const Leaf& leaf : cli.leaves()) {
    if (!leaf.app->parsed()) continue;
    const CommandResult result = RunLeaf(leaf, s, out, err);
    if (result.ok()) return *result;
    err << "aiboctl " << leaf.name << ": error: " << result.status().message() << '\n';
    return kExitUsage;
  }
  err << "aiboctl: error: no subcommand; run aiboctl --help\n";
  return kExitUsage;
}

}  // namespace aibo::aiboctl
