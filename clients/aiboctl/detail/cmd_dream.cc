// aiboctl dream start|cancel|watch: offline replay (dreaming) and its progress.
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/output.h"

namespace aibo::aiboctl::detail {
namespace {

nlohmann::json DreamJson(const v1::DreamProgress& p) {
  return {{"dream_id", p.dream_id()},
          {"phase", p.phase()},
          {"done", p.done()},
          {"installed", p.installed()},
          {"sweep", p.sweep()},
          {"fraction", p.fraction()},
          {"episodes", p.episodes()},
          {"transitions", p.transitions()},
          {"episodes_done", p.episodes_done()},
          {"episodes_total", p.episodes_total()},
          {"updates", p.updates()},
          {"planning_updates", p.planning_updates()},
          {"max_change", p.max_change()},
          {"eta_s", p.eta_s()},
          {"converged", p.converged()},
          {"message", p.message()}};
}

}  // namespace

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
  v1::CancelDreamingReply r;
  if (!s.Call(&v1::Control::Stub::CancelDreaming, v1::CancelDreamingRequest(), &r))
    return kExitServerError;
  if (s.is_json()) {
    s.Emit({{"cancelled", r.cancelled()}});
  } else {
    s.out() << (r.cancelled() ? "dreaming cancelled\n" : "no dream was running\n");
  }
  return kExitOk;
}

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
        s.Emit({{"dream_id", d.dream_id()},
                {"phase", d.phase()},
                {"done", d.done()},
                {"installed", d.installed()},
                {"sweep", d.sweep()},
                {"fraction", d.fraction()},
                {"updates", d.updates()},
                {"max_change", d.max_change()}});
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

}  // namespace aibo::aiboctl::detail
