#include "storage/log_record.h"

#include <array>
#include <cmath>
#include <utility>

#include "common/quote.h"
#include "storage/record_payload.h"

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
  return InvalidArgumentError("unknown log record kind '" + QuoteForError(name) + "'");
}

namespace {

// `value` as enum E when it is in [0, count); INVALID_ARGUMENT naming `field`.
template <typename E>
StatusOr<E> EnumFromInt(int64_t value, int64_t first, int64_t count, const char* field) {
  if (value >= first && value < first + count) return static_cast<E>(value);
  return InvalidArgumentError(std::string(field) + " " + std::to_string(value) +
                              " is not one of " + std::to_string(first) + ".." +
                              std::to_string(first + count - 1));
}

}  // namespace

StatusOr<RecordKind> RecordKindFromInt(int64_t value) {
  return EnumFromInt<RecordKind>(value, 1, static_cast<int64_t>(kNames.size()), "kind");
}
StatusOr<learning::ActionId> RecordActionFromInt(int64_t value) {
  return EnumFromInt<learning::ActionId>(value, 0, learning::kNumActions, "action id");
}
StatusOr<learning::ActionSource> RecordSourceFromInt(int64_t value) {
  return EnumFromInt<learning::ActionSource>(value, 0, 3, "action source");
}
StatusOr<learning::Outcome> RecordOutcomeFromInt(int64_t value) {
  return EnumFromInt<learning::Outcome>(value, 0, 4, "outcome");
}
StatusOr<learning::RewardKind> RecordRewardKindFromInt(int64_t value) {
  return EnumFromInt<learning::RewardKind>(value, 0, 4, "reward kind");
}

Status CheckRecord(const LogRecord& r, const learning::LearnerConfig& config) {
  auto damaged = [&r](const std::string& what) {
    return DataLossError("log record " + std::to_string(r.seq) + " (" +
                         std::string(RecordKindName(r.kind)) + ", episode " +
                         std::to_string(r.episode) + ") is damaged: " + what);
  };
  if (!r.damage.empty()) return damaged(r.damage);
  auto enabled = [&](const char* field) -> Status {
    if (config.actions.Contains(r.action)) return Status::Ok();
    return damaged(std::string(field) + " " + std::to_string(static_cast<int>(r.action)) +
                   " (" + learning::ActionNameForId(static_cast<int>(r.action)) +
                   ") is not enabled in the store's config");
  };
  if (r.kind == RecordKind::kFrame) {
    if (r.raw.size() != config.sensors.size()) {
      return damaged("it holds " + std::to_string(r.raw.size()) + " sensor values, the " +
                     "config has " + std::to_string(config.sensors.size()) + " sensors");
    }
    for (size_t i = 0; i < r.raw.size(); ++i) {
      if (!std::isfinite(r.raw[i])) {
        return damaged("sensor '" + config.sensors[i].name + "' is " +
                       (std::isnan(r.raw[i]) ? "NaN" : "infinite"));
      }
    }
    if (r.transition) return enabled("the completed action");
  }
  if (r.kind == RecordKind::kAct) return enabled("action");
  if (r.kind == RecordKind::kSetParams) {
    if (StatusOr<learning::LiveParams> p = DecodeLiveParams(r.payload); !p.ok()) {
      return damaged(p.status().message());
    }
  }
  if (r.kind == RecordKind::kDream) {
    if (StatusOr<learning::DreamOptions> o = DecodeDreamOptions(r.payload); !o.ok()) {
      return damaged(o.status().message());
    }
  }
  return Status::Ok();
}

}  // namespace aibo::storage
