#include "storage/recorder.h"

#include <algorithm>
#include <chrono>
#include <future>
#include <unordered_set>
#include <utility>

namespace aibo::storage {

using learning::ActionSource;

StatusOr<RecoveryStats> Recover(Store* store, learning::Learner* learner,
                                const RecoverOptions& options) {
  AIBO_RETURN_IF_ERROR(store->Resume());
  AIBO_ASSIGN_OR_RETURN(std::vector<EpisodeInfo> episodes, store->Episodes());
  std::unordered_set<uint64_t> deleted;
  uint64_t min_seq = 0;
  for (const EpisodeInfo& e : episodes) {
    if (!e.deleted) continue;
    deleted.insert(e.id);
    min_seq = std::max(min_seq, e.deleted_seq);
  }
  RecoveryStats stats;
  Replayer replayer(learner, std::move(deleted));
  replayer.set_clock(options.clock);
  struct ShowLive {
    learning::ReplayClock* clock;
    ~ShowLive() {
      if (clock != nullptr) clock->ShowLive();
    }
  } show_live{options.clock};
  replayer.set_dream_source(
      [store](uint64_t upto) { return CollectDreamEpisodes(*store, upto); });
  std::optional<Snapshot> snap;
  if (!options.ignore_snapshots) {
    AIBO_ASSIGN_OR_RETURN(snap, store->LatestSnapshot(store->config_hash(), min_seq));
  }
  uint64_t after = 0;
  if (snap) {
    Status s = learner->LoadState(snap->learner_state);
    if (!s.ok()) return s.WithContext("snapshot " + std::to_string(snap->id));
    replayer.SetAnchors(std::move(snap->anchors));
    stats.used_snapshot = true;
    stats.snapshot_seq = after = snap->covers_seq;
  } else {
    stats.rederived = store->config_changed();
  }
  uint64_t total = 0;
  if (options.progress) {
    AIBO_ASSIGN_OR_RETURN(total, store->CountRecords(after));
  }
  AIBO_RETURN_IF_ERROR(store->ReadLog(after, [&](const LogRecord& r) -> Status {
    // Damage is told apart from a re-derivation's refusals (counted in
    // stats.replay) before the learner sees the record: a damaged one could
    // otherwise be replayed as something it never was.
    if (Status damaged = CheckRecord(r, store->config()); !damaged.ok()) {
      if (!options.salvage) return damaged;
      if (stats.salvaged++ == 0) stats.first_salvaged = damaged.message();
    } else {
      AIBO_RETURN_IF_ERROR(replayer.Apply(r, /*strict=*/false));
    }
    ++stats.replayed;
    if (options.progress &&
        stats.replayed % std::max<uint64_t>(1, options.progress_every) == 0) {
      options.progress(stats.replayed, total);
    }
    return Status::Ok();
  }));
  if (options.progress) options.progress(stats.replayed, total);
  stats.replay = replayer.stats();
  stats.anchors = replayer.anchors();
  return stats;
}

StatusOr<std::unique_ptr<Recorder>> Recorder::Create(
    Store* store, const learning::LearnerOptions& learner,
    const RecorderOptions& options) {
  std::unique_ptr<Recorder> r(new Recorder(store, learner, options));
  AIBO_RETURN_IF_ERROR(r->Rebuild(options.recover));
  return r;
}

Status Recorder::Rebuild(const RecoverOptions& options) {
  AIBO_ASSIGN_OR_RETURN(std::unique_ptr<learning::Learner> fresh,
                        learning::MakeLearner(store_->config(), learner_options_));
  RecoverOptions replaying = options;
  replaying.clock = clock_.get();
  AIBO_ASSIGN_OR_RETURN(RecoveryStats stats, Recover(store_, fresh.get(), replaying));
  AIBO_ASSIGN_OR_RETURN(
      std::unique_ptr<LogWriter> writer,
      LogWriter::Create(store_, fresh.get(), stats.anchors, options_.writer));
  learner_ = std::move(fresh);
  writer_ = std::move(writer);
  recovery_ = std::move(stats);
  // What was replayed need not be replayed again next time.
  if (recovery_.replayed > 0 && store_->read_only_reason().empty()) writer_->Snapshot();
  return Status::Ok();
}

StatusOr<learning::StepResult> Recorder::Observe(std::span<const double> raw,
                                                 AckCallback done) {
  AIBO_ASSIGN_OR_RETURN(learning::StepResult s, learner_->Observe(raw));
  writer_->Frame(raw, s, std::move(done));
  return s;
}

StatusOr<learning::Choice> Recorder::Choose(AckCallback done) {
  AIBO_RETURN_IF_ERROR(learner_->ChooseInto(&choice_));
  writer_->Action(choice_.action, ActionSource::kPolicy, choice_.probabilities,
                  std::move(done));
  return choice_;
}

Status Recorder::Act(learning::ActionId action, ActionSource source, AckCallback done) {
  AIBO_RETURN_IF_ERROR(learner_->Act(action, source));
  writer_->Action(action, source, {}, std::move(done));
  return Status::Ok();
}

StatusOr<learning::FeedbackResult> Recorder::Praise(AckCallback done) {
  AIBO_ASSIGN_OR_RETURN(learning::FeedbackResult f, learner_->Praise());
  writer_->Feedback(true, f, std::move(done));
  return f;
}

StatusOr<learning::FeedbackResult> Recorder::Scold(AckCallback done) {
  AIBO_ASSIGN_OR_RETURN(learning::FeedbackResult f, learner_->Scold());
  writer_->Feedback(false, f, std::move(done));
  return f;
}

StatusOr<learning::FeedbackResult> Recorder::JudgeEnding(bool positive,
                                                         AckCallback done) {
  AIBO_ASSIGN_OR_RETURN(learning::FeedbackResult f, learner_->JudgeEnding(positive));
  writer_->EndingJudged(positive, f, std::move(done));
  return f;
}

Status Recorder::EndEpisode(learning::Outcome outcome, AckCallback done) {
  learner_->EndEpisode(outcome);
  writer_->EpisodeEnd(outcome, std::move(done));
  return Status::Ok();
}

Status Recorder::Interrupt(AckCallback done) {
  learner_->Interrupt();
  writer_->Interrupt(std::move(done));
  return Status::Ok();
}

Status Recorder::RemoveRewardEntry(uint64_t id, AckCallback done) {
  AIBO_RETURN_IF_ERROR(learner_->RemoveRewardEntry(id));
  writer_->RewardEntryRemoved(id, std::move(done));
  return Status::Ok();
}

Status Recorder::SetLiveParams(const learning::LiveParams& params, AckCallback done) {
  AIBO_RETURN_IF_ERROR(learner_->SetLiveParams(params));
  writer_->ParamsChanged(params, std::move(done));
  return Status::Ok();
}

Status Recorder::InstallDream(learning::QTable table,
                              const learning::DreamOptions& options, uint64_t upto_seq,
                              AckCallback done) {
  AIBO_RETURN_IF_ERROR(learner_->ReplaceTable(std::move(table)));
  writer_->DreamInstalled(options, upto_seq, std::move(done));
  return Status::Ok();
}

Status Recorder::DeleteEpisode(uint64_t episode, const RecoverOptions& options) {
  AIBO_RETURN_IF_ERROR(writer_->EpisodeDeleted(episode));
  return Rebuild(options);
}

Status Recorder::Resync() { return Rebuild(options_.recover); }

Status Recorder::Close() {
  if (!store_->read_only_reason().empty()) return Status::Ok();  // nothing to keep
  std::promise<Status> p;
  std::future<Status> f = p.get_future();
  writer_->Snapshot([&p](const Status& s) { p.set_value(s); });
  Status snap = f.get();
  AIBO_RETURN_IF_ERROR(store_->Flush());
  return snap;
}

}  // namespace aibo::storage
