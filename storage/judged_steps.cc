#include "storage/judged_steps.h"

#include <utility>

namespace aibo::storage {

JudgedStepReader::JudgedStepReader(learning::AmbiguityFinder* finder,
                                   learning::ActionSet actions,
                                   std::unordered_set<uint64_t> skipped_episodes)
    : finder_(finder),
      actions_(std::move(actions)),
      skipped_(std::move(skipped_episodes)) {}

Status JudgedStepReader::Judge(const LogRecord& r, bool positive, const Episode& e) {
  learning::JudgedStep step{e.key, positive, e.id, e.raw, e.previous_raw, e.history};
  Status s = finder_->Add(step);
  if (!s.ok())
    return Status(s.code(), "record " + std::to_string(r.seq) + ": " + s.message());
  ++stats_.judgements;
  return Status::Ok();
}

Status JudgedStepReader::Add(const LogRecord& r) {
  const uint64_t owner = r.kind == RecordKind::kJudgeEnding ? r.target : r.episode;
  const bool judges = r.kind == RecordKind::kPraise || r.kind == RecordKind::kScold ||
                      r.kind == RecordKind::kJudgeEnding;
  if ((r.in_episode() || r.kind == RecordKind::kJudgeEnding) && skipped_.count(owner)) {
    if (judges) ++stats_.skipped;
    return Status::Ok();
  }
  if (r.in_episode() && r.episode != episode_.id) {
    episode_ = Episode{};
    episode_.id = r.episode;
  }
  Episode& e = episode_;
  Status s = Status::Ok();
  switch (r.kind) {
    case RecordKind::kFrame:
      e.previous_raw = std::move(e.raw);
      e.raw = r.raw;
      if (r.transition) {
        // As the learner keys feedback: the last transition, to the state now.
        e.key = learning::TransitionKey{true, r.previous, actions_.IndexOf(r.action),
                                        r.state};
        e.acting = false;
      } else {
        e.key.state = r.state;
      }
      if (r.final) {
        ending_ = Ending{e.id, learning::JudgedStep{e.key, false, e.id, e.raw,
                                                    e.previous_raw, e.history}};
      }
      break;
    case RecordKind::kAct:
      e.history.push_back(r.action);
      e.acting = true;
      break;
    case RecordKind::kInterrupt:
      // The action in flight is forgotten, and so is the transition behind.
      if (e.acting && !e.history.empty()) e.history.pop_back();
      e.acting = false;
      e.key = learning::TransitionKey{false, 0, -1, e.key.state};
      break;
    case RecordKind::kPraise:
    case RecordKind::kScold:
      if (r.target != 0) {  // 0: reached earlier in the episode, not stored
        entries_.emplace(r.target, e.key);
        s = Judge(r, r.kind == RecordKind::kPraise, e);
      }
      break;
    case RecordKind::kJudgeEnding:
      if (ending_ && ending_->episode == r.target) {
        Episode judged{ending_->episode, ending_->step.raw, ending_->step.previous_raw,
                       ending_->step.key, ending_->step.history};
        s = Judge(r, r.outcome == learning::Outcome::kSuccess, judged);
        ending_.reset();
      }
      break;
    case RecordKind::kRemoveRewardEntry:
      if (auto it = entries_.find(r.target); it != entries_.end()) {
        finder_->Forget(it->second);
        entries_.erase(it);
      }
      break;
    default:
      break;
  }
  if (r.ends_episode()) episode_ = Episode{};
  return s;
}

StatusOr<JudgedStepStats> CollectJudgedSteps(const Store& store,
                                             learning::AmbiguityFinder* finder) {
  AIBO_ASSIGN_OR_RETURN(std::vector<EpisodeInfo> episodes, store.Episodes());
  std::unordered_set<uint64_t> skipped;
  for (const EpisodeInfo& e : episodes) {
    if (e.deleted || e.config_hash != store.config_hash()) skipped.insert(e.id);
  }
  JudgedStepReader reader(finder, store.config().actions, std::move(skipped));
  AIBO_RETURN_IF_ERROR(store.ReadLog(0, [&](const LogRecord& r) {
    // A damaged record (one a salvaging recovery skipped) judges nothing.
    return CheckRecord(r, store.config()).ok() ? reader.Add(r) : Status::Ok();
  }));
  return reader.stats();
}

}  // namespace aibo::storage
