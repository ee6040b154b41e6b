#include "storage/log_record.h"

#include <array>
#include <utility>

namespace aibo::storage {
namespace {

constexpr std::array<std::pair<RecordKind, std::string_view>, 11> kNames = {{
    {RecordKind::kFrame, "frame"},
    {RecordKind::kAct, "act"},
    {RecordKind::kPraise, "praise"},
    {RecordKind::kScold, "scold"},
    {RecordKind::kEndEpisode, "end_episode"},
    {RecordKind::kInterrupt, "interrupt"},
    {RecordKind::kRemoveRewardEntry, "remove_reward_entry"},
    {RecordKind::kDeleteEpisode, "delete_episode"},
    {RecordKind::kSetParams, "set_params"},
    {RecordKind::kDream, "dream"},
    {RecordKind::kJudgeEnding, "judge_ending"},
}};

}  // namespace

std::string_view RecordKindName(RecordKind kind) {
  for (const auto& [k, name] : kNames) {
    if (k == kind) return name;
  }
  return "unknown";
}

StatusOr<RecordKind> RecordKindFromName(std::string_view name) {
  for (const auto& [k, n] : kNames) {
    if (n == name) return k;
  }
  return InvalidArgumentError("unknown log record kind '" + std::string(name) + "'");
}

}  // namespace aibo::storage
