// aiboctl rewards list|delete: the learnt reward states.
#include <nlohmann/json.hpp>

#include "aibo/v1/policy.grpc.pb.h"
#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/output.h"

namespace aibo::aiboctl::detail {

using nlohmann::json;

CommandResult CmdRewardsList(Session& s) {
  v1::ListRewardEntriesReply r;
  if (!s.Call(&v1::Policy::Stub::ListRewardEntries, v1::ListRewardEntriesRequest(), &r))
    return kExitServerError;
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
  v1::DeleteRewardEntryRequest req;
  req.set_id(s.settings().id);
  v1::DeleteRewardEntryReply r;
  if (!s.Call(&v1::Policy::Stub::DeleteRewardEntry, req, &r)) return kExitServerError;
  if (s.is_json()) {
    s.Emit({{"deleted", s.settings().id}});
  } else {
    s.out() << "deleted reward state " << s.settings().id << '\n';
  }
  return kExitOk;
}

}  // namespace aibo::aiboctl::detail
