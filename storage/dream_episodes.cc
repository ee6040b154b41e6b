#include "storage/dream_episodes.h"

#include <utility>

namespace aibo::storage {

void DreamEpisodeBuilder::CloseRun() {
  if (run_ && !run_->steps.empty()) runs_.push_back(std::move(*run_));
  run_.reset();
}

void DreamEpisodeBuilder::CloseEpisode(learning::Outcome outcome, int64_t end_micros) {
  CloseRun();
  for (learning::DreamEpisode& e : runs_) {
    e.outcome = outcome;
    e.end_time_micros = end_micros;
    e.mode = mode_;
    done_.push_back(std::move(e));
  }
  runs_.clear();
}

void DreamEpisodeBuilder::Add(const LogRecord& r) {
  if (!r.in_episode() || deleted_.count(r.episode) != 0) return;
  if (r.episode != episode_) {
    // An episode left open (aibod stopped mid-episode): its runs count, unjudged.
    CloseEpisode(learning::Outcome::kNone, r.time_micros);
    episode_ = r.episode;
    mode_ = r.mode;
  }
  if (!r.mode.empty() && mode_.empty()) mode_ = r.mode;
  switch (r.kind) {
    case RecordKind::kFrame:
      if (!r.transition) {
        CloseRun();
        run_.emplace();
        run_->start_raw = r.raw;
      } else if (run_) {
        run_->steps.push_back(learning::DreamStep{r.raw, r.action, source_});
      }
      break;
    case RecordKind::kAct:
      source_ = r.source;
      break;
    case RecordKind::kInterrupt:
      CloseRun();
      break;
    default:
      break;
  }
  if (r.ends_episode()) {
    learning::Outcome outcome = r.outcome;
    if (r.kind == RecordKind::kPraise) outcome = learning::Outcome::kSuccess;
    if (r.kind == RecordKind::kScold) outcome = learning::Outcome::kFailure;
    CloseEpisode(outcome, r.time_micros);
    episode_ = 0;
    mode_.clear();
  }
}

std::vector<learning::DreamEpisode> DreamEpisodeBuilder::Finish() {
  CloseEpisode(learning::Outcome::kNone, 0);
  return std::move(done_);
}

StatusOr<std::vector<learning::DreamEpisode>> CollectDreamEpisodes(const Store& store,
                                                                   uint64_t upto_seq) {
  AIBO_ASSIGN_OR_RETURN(std::vector<EpisodeInfo> episodes, store.Episodes());
  std::unordered_set<uint64_t> deleted;
  for (const EpisodeInfo& e : episodes) {
    // Every deletion counts, also one made after the dream: a replay re-derives
    // the learner as if the deleted episode had never been recorded.
    if (e.deleted) deleted.insert(e.id);
  }
  DreamEpisodeBuilder builder(std::move(deleted));
  Status s = store.ReadLog(0, [&](const LogRecord& r) -> Status {
    if (r.seq > upto_seq) return CancelledError("");  // read far enough
    // What a salvaging recovery skipped, every dream skips too (CheckRecord).
    if (CheckRecord(r, store.config()).ok()) builder.Add(r);
    return Status::Ok();
  });
  if (!s.ok() && s.code() != StatusCode::kCancelled) return s;
  return builder.Finish();
}

}  // namespace aibo::storage
