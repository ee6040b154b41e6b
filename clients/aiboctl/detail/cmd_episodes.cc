// aiboctl episodes list|show|delete: the recorded episodes.
#include <iomanip>
#include <nlohmann/json.hpp>

#include "aibo/v1/policy.grpc.pb.h"
#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/output.h"

namespace aibo::aiboctl::detail {

using nlohmann::json;

CommandResult CmdEpisodesList(Session& s) {
  v1::ListEpisodesReply r;
  if (!s.Call(&v1::Policy::Stub::ListEpisodes, v1::ListEpisodesRequest(), &r))
    return kExitServerError;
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
  v1::GetEpisodeRequest req;
  req.set_id(s.settings().id);
  v1::Episode r;
  if (!s.Call(&v1::Policy::Stub::GetEpisode, req, &r)) return kExitServerError;
  if (s.is_json()) {
    s.Emit(EpisodeJson(r.summary()));
  } else {
    s.out() << "episode " << r.summary().id() << ": " << r.summary().steps() << " steps, "
            << OutcomeName(r.summary().outcome()) << '\n';
  }
  return kExitOk;
}

CommandResult CmdEpisodesDelete(Session& s) {
  v1::DeleteEpisodeRequest req;
  req.set_id(s.settings().id);
  v1::DeleteEpisodeReply r;
  if (!s.Call(&v1::Policy::Stub::DeleteEpisode, req, &r)) return kExitServerError;
  if (s.is_json()) {
    s.Emit({{"deleted", s.settings().id}});
  } else {
    s.out() << "deleted episode " << s.settings().id << '\n';
  }
  return kExitOk;
}

}  // namespace aibo::aiboctl::detail
