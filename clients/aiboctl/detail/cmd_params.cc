// aiboctl params get|set, snapshot: the learning parameters and Q-table snapshots.
#include <iomanip>
#include <nlohmann/json.hpp>
#include <string_view>

#include "aibo/v1/control.grpc.pb.h"
#include "clients/aiboctl/detail/commands.h"

namespace aibo::aiboctl::detail {
namespace {

using nlohmann::json;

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

}  // namespace

CommandResult CmdParamsGet(Session& s) {
  v1::LearnerParams p;
  if (!s.Call(&v1::Control::Stub::GetParams, v1::GetParamsRequest(), &p))
    return kExitServerError;
  PrintParams(s, p);
  return kExitOk;
}

CommandResult CmdParamsSet(Session& s, const ParamsGiven& given) {
  const Settings& set = s.settings();
  v1::SetParamsRequest req;
  auto* p = req.mutable_params();
  if (given.alpha) p->set_alpha(set.alpha);
  if (given.gamma) p->set_gamma(set.gamma);
  if (given.lambda) p->set_lambda(set.lambda);
  if (given.beta) p->set_beta(set.beta);
  if (given.r_rc) p->set_remote_control_reward(set.r_rc);
  if (given.memory_length) p->set_memory_length(set.memory_length);
  req.set_reset_table(set.reset_table);
  if (p->ByteSizeLong() == 0 && !set.reset_table) {
    return InvalidArgumentError(
        "params set: nothing to set; give at least one of --alpha, "
        "--gamma, --lambda, --beta, --r-rc, --memory-length, "
        "--reset-table");
  }
  v1::LearnerParams reply;
  if (!s.Call(&v1::Control::Stub::SetParams, req, &reply)) return kExitServerError;
  PrintParams(s, reply);
  return kExitOk;
}

CommandResult CmdSnapshot(Session& s) {
  v1::SnapshotReply r;
  if (!s.Call(&v1::Control::Stub::Snapshot, v1::SnapshotRequest(), &r))
    return kExitServerError;
  if (s.is_json()) {
    s.Emit({{"snapshot_id", r.snapshot_id()}, {"bytes", r.bytes()}});
  } else {
    s.out() << "snapshot " << r.snapshot_id() << " (" << r.bytes() << " bytes)\n";
  }
  return kExitOk;
}

}  // namespace aibo::aiboctl::detail
