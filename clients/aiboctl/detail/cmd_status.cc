// aiboctl status, mode get|set, health: what aibod is doing, and whether it serves.
#include <grpcpp/generic/generic_stub.h>

#include <future>
#include <iomanip>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"
#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/output.h"

namespace aibo::aiboctl::detail {
namespace {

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

}  // namespace

CommandResult CmdStatus(Session& s) {
  v1::StatusReply r;
  if (!s.Call(&v1::Control::Stub::GetStatus, v1::GetStatusRequest(), &r))
    return kExitServerError;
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
            {"person",
             {{"consistency", r.person().consistency()},
              {"repeated_judgements", r.person().repeated_judgements()},
              {"disagreements", r.person().disagreements()},
              {"lead_to_end", r.person().lead_to_end()}}},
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
  const v1::PersonConsistency& p = r.person();
  row("person") << "consistency " << std::fixed << std::setprecision(2) << p.consistency()
                << std::defaultfloat << " (" << p.disagreements() << " of "
                << p.repeated_judgements() << " repeated judgements disagreed)\n";
  row("") << "a final state ends an episode by itself "
          << (p.lead_to_end() <= 1
                  ? std::string("once judged")
                  : "once its verdict leads by " + std::to_string(p.lead_to_end()))
          << '\n';
  row("store") << r.store_health() << '\n';
  row("teleop") << (r.teleop_holder().empty() ? "(free)" : r.teleop_holder()) << '\n';
  row("uptime") << std::fixed << std::setprecision(1) << r.uptime_s() << " s\n";
  row("fingerprint") << std::hex << r.fingerprint() << std::dec << '\n';
  return kExitOk;
}

CommandResult CmdModeGet(Session& s) {
  v1::ModeReply r;
  if (!s.Call(&v1::Control::Stub::GetMode, v1::GetModeRequest(), &r))
    return kExitServerError;
  if (s.is_json()) {
    s.Emit({{"mode", r.mode()}});
  } else {
    s.out() << r.mode() << '\n';
  }
  return kExitOk;
}

CommandResult CmdModeSet(Session& s) {
  v1::SetModeRequest req;
  req.set_mode(s.settings().mode);
  v1::ModeReply r;
  if (!s.Call(&v1::Control::Stub::SetMode, req, &r)) return kExitServerError;
  if (s.is_json()) {
    s.Emit({{"mode", r.mode()}, {"previous", r.previous()}});
  } else {
    s.out() << r.mode() << " (was " << r.previous() << ")\n";
  }
  return kExitOk;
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
    s.err() << "aiboctl health: aibod at " << s.address() << " reports " << name
            << (service.empty() ? "" : " for service '" + service + "'")
            << "; it may be starting or stopping, see its log.\n";
    return kExitServerError;
  }
  return kExitOk;
}

}  // namespace aibo::aiboctl::detail
