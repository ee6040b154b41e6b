// aiboctl episodes list|show|delete: the recorded episodes.
#include <iomanip>
#include <nlohmann/json.hpp>

#include "aibo/v1/policy.grpc.pb.h"
#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/output.h"

namespace aibo::aiboctl::detail {

using nlohmann::json;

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

}  // namespace aibo::aiboctl::detail
