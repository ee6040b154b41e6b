#include "storage/replay.h"

#include <algorithm>
#include <utility>

#include "learning/dreamer.h"
#include "storage/record_payload.h"

namespace aibo::storage {

using learning::ActionSource;
using learning::RewardKind;

Replayer::Replayer(learning::Learner* learner,
                   std::unordered_set<uint64_t> deleted_episodes)
    : learner_(learner), deleted_(std::move(deleted_episodes)) {}

void Replayer::SetAnchors(std::unordered_map<uint64_t, uint64_t> anchors) {
  anchors_ = std::move(anchors);
  by_anchor_.clear();
  next_id_ = 1;
  auto next = anchors_.find(0);
  if (next != anchors_.end()) {
    next_id_ = next->second;
    anchors_.erase(next);
  }
  for (const auto& [id, seq] : anchors_) by_anchor_[seq] = id;
  anchors_[0] = next_id_;
}

uint64_t Replayer::AnchorFor(uint64_t entry_id) const {
  auto it = entry_id == 0 ? anchors_.end() : anchors_.find(entry_id);
  return it == anchors_.end() ? 0 : it->second;
}

void Replayer::NoteApplied(const LogRecord& record, size_t created,
                           uint64_t feedback_entry) {
  if (record.kind == RecordKind::kRemoveRewardEntry) {
    auto it = anchors_.find(record.target);
    if (record.target != 0 && it != anchors_.end()) {
      by_anchor_.erase(it->second);
      anchors_.erase(it);
    }
    return;
  }
  for (size_t i = 0; i < created; ++i) {
    // Praise and scolding name their entry; a new remote-control entry takes
    // the next id, as the model assigns ids in order.
    const uint64_t id = feedback_entry != 0 ? feedback_entry : next_id_;
    next_id_ = std::max(next_id_, id + 1);
    anchors_[id] = record.seq;
    by_anchor_[record.seq] = id;
  }
  anchors_[0] = next_id_;
}

Status Replayer::Call(const LogRecord& r) {
  switch (r.kind) {
    case RecordKind::kFrame: {
      const size_t before = learner_->reward_model().size();
      auto result = learner_->Observe(std::span<const double>(r.raw));
      if (!result.ok()) return result.status();
      NoteApplied(r, learner_->reward_model().size() - before, 0);
      return Status::Ok();
    }
    case RecordKind::kAct:
      return learner_->Act(r.action, r.source);
    case RecordKind::kPraise:
    case RecordKind::kScold: {
      const size_t before = learner_->reward_model().size();
      auto result =
          r.kind == RecordKind::kPraise ? learner_->Praise() : learner_->Scold();
      if (!result.ok()) return result.status();
      NoteApplied(r, learner_->reward_model().size() - before, result->reward_entry);
      return Status::Ok();
    }
    case RecordKind::kJudgeEnding: {
      const size_t before = learner_->reward_model().size();
      auto result = learner_->JudgeEnding(r.outcome == learning::Outcome::kSuccess);
      if (!result.ok()) return result.status();
      NoteApplied(r, learner_->reward_model().size() - before, result->reward_entry);
      return Status::Ok();
    }
    case RecordKind::kEndEpisode:
      learner_->EndEpisode(r.outcome);
      return Status::Ok();
    case RecordKind::kInterrupt:
      learner_->Interrupt();
      return Status::Ok();
    case RecordKind::kRemoveRewardEntry: {
      uint64_t id = r.target;
      if (r.anchor_seq != 0) {
        auto it = by_anchor_.find(r.anchor_seq);
        if (it != by_anchor_.end()) id = it->second;
      }
      Status s = learner_->RemoveRewardEntry(id);
      if (s.ok()) {
        LogRecord noted = r;
        noted.target = id;
        NoteApplied(noted, 0, 0);
      }
      return s;
    }
    case RecordKind::kDeleteEpisode:
      // Deletions act before the replay starts: the caller passes the deleted
      // episodes to the constructor.
      return Status::Ok();
    case RecordKind::kSetParams: {
      AIBO_ASSIGN_OR_RETURN(learning::LiveParams p, DecodeLiveParams(r.payload));
      return learner_->SetLiveParams(p);
    }
    case RecordKind::kDream: {
      AIBO_ASSIGN_OR_RETURN(learning::DreamOptions options, DecodeDreamOptions(r.payload));
      if (!dream_source_) {
        return FailedPreconditionError("a dream record needs the stored episodes");
      }
      AIBO_ASSIGN_OR_RETURN(std::vector<learning::DreamEpisode> episodes,
                            dream_source_(r.target));
      std::unique_ptr<learning::DreamInputs> inputs;
      AIBO_RETURN_IF_ERROR(learner_->CopyDreamInputs(&inputs));
      AIBO_ASSIGN_OR_RETURN(learning::DreamResult result,
                            learning::Dream(*inputs, episodes, options));
      return learner_->ReplaceTable(std::move(result.table));
    }
  }
  return InvalidArgumentError("unknown log record kind " +
                              std::to_string(static_cast<int>(r.kind)));
}

Status Replayer::Apply(const LogRecord& record, bool strict) {
  if ((record.in_episode() && deleted_.count(record.episode)) ||
      (record.kind == RecordKind::kJudgeEnding && deleted_.count(record.target))) {
    ++stats_.deleted;
    return Status::Ok();
  }
  if (clock_ != nullptr) clock_->ShowRecorded(record.time_micros);
  Status s = Call(record);
  if (!s.ok()) {
    if (strict) {
      return DataLossError("log record " + std::to_string(record.seq) + " (" +
                           std::string(RecordKindName(record.kind)) +
                           ") cannot be replayed: " + s.ToString());
    }
    if (stats_.skipped++ == 0) {
      stats_.first_skip = "record " + std::to_string(record.seq) + " (" +
                          std::string(RecordKindName(record.kind)) + "): " + s.ToString();
    }
    return Status::Ok();
  }
  ++stats_.applied;
  return Status::Ok();
}

Status Replayer::ApplyAll(std::span<const LogRecord> records, bool strict) {
  for (const LogRecord& r : records) AIBO_RETURN_IF_ERROR(Apply(r, strict));
  return Status::Ok();
}

Status ReplayInto(learning::Learner* learner, std::span<const LogRecord> records,
                  learning::ReplayClock* clock) {
  std::unordered_set<uint64_t> deleted;
  for (const LogRecord& r : records) {
    if (r.kind == RecordKind::kDeleteEpisode) deleted.insert(r.target);
  }
  std::unordered_set<uint64_t> dream_deleted = deleted;
  Replayer replayer(learner, std::move(deleted));
  replayer.set_dream_source(
      [records, dream_deleted](
          uint64_t upto) -> StatusOr<std::vector<learning::DreamEpisode>> {
        DreamEpisodeBuilder builder(dream_deleted);
        for (const LogRecord& r : records) {
          if (r.seq <= upto) builder.Add(r);
        }
        return builder.Finish();
      });
  replayer.set_clock(clock);
  return replayer.ApplyAll(records, /*strict=*/true);
}

}  // namespace aibo::storage
