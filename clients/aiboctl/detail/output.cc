#include "clients/aiboctl/detail/output.h"

#include <algorithm>
#include <iomanip>

namespace aibo::aiboctl::detail {

using nlohmann::json;

std::string Key(uint64_t k) { return std::to_string(k); }

std::string_view KindName(v1::RewardKind k) {
  switch (k) {
    case v1::REWARD_KIND_REMOTE_CONTROL:
      return "remote_control";
    case v1::REWARD_KIND_POSITIVE_FINAL:
      return "positive_final";
    case v1::REWARD_KIND_NEGATIVE_FINAL:
      return "negative_final";
    default:
      return "none";
  }
}

std::string_view OutcomeName(v1::Outcome o) {
  switch (o) {
    case v1::OUTCOME_SUCCESS:
      return "success";
    case v1::OUTCOME_FAILURE:
      return "failure";
    case v1::OUTCOME_ABORTED:
      return "aborted";
    default:
      return "none";
  }
}

json ActionJson(const v1::Action& a) { return {{"id", a.id()}, {"name", a.name()}}; }

json EntryJson(const v1::RewardEntry& e) {
  json j = {{"id", e.id()},
            {"kind", KindName(e.kind())},
            {"keyed_on_transition", e.keyed_on_transition()},
            {"state", Key(e.state())},
            {"counts",
             {{"remote_control", e.remote_control()},
              {"positive", e.positive()},
              {"negative", e.negative()}}},
            {"reward", e.reward()}};
  if (e.keyed_on_transition()) {
    j["previous_state"] = Key(e.previous_state());
    j["action_id"] = e.action_id();
  }
  return j;
}

void PrintEntryText(std::ostream& o, const v1::RewardEntry& e) {
  o << std::left << std::setw(6) << e.id() << std::setw(16) << KindName(e.kind())
    << "state " << e.state();
  if (e.keyed_on_transition()) {
    o << " after state " << e.previous_state() << " action " << e.action_id();
  }
  o << "  worth " << e.reward() << " (rc " << e.remote_control() << ", +" << e.positive()
    << ", -" << e.negative() << ")\n";
}

json EpisodeJson(const v1::EpisodeSummary& e) {
  return {{"id", e.id()}, {"steps", e.steps()}, {"outcome", OutcomeName(e.outcome())}};
}

void DrawProgress(std::ostream& err, double fraction, const std::string& detail) {
  constexpr int kWidth = 30;
  fraction = std::clamp(fraction, 0.0, 1.0);
  const int n = static_cast<int>(fraction * kWidth + 0.5);
  err << "\r[" << std::string(n, '#') << std::string(kWidth - n, '.') << "] "
      << std::setw(3) << static_cast<int>(fraction * 100 + 0.5) << "%" << detail
      << std::flush;
}

}  // namespace aibo::aiboctl::detail
