#include "storage/log_writer.h"

#include <algorithm>
#include <chrono>
#include <future>
#include <utility>

#include "storage/record_payload.h"

namespace aibo::storage {

StatusOr<std::unique_ptr<LogWriter>> LogWriter::Create(
    Store* store, const learning::Learner* learner,
    std::unordered_map<uint64_t, uint64_t> anchors, const LogWriterOptions& options) {
  AIBO_ASSIGN_OR_RETURN(std::vector<EpisodeInfo> episodes, store->Episodes());
  std::unique_ptr<LogWriter> w(new LogWriter(store, learner, options));
  w->anchors_.SetAnchors(std::move(anchors));
  w->reward_size_ = learner->reward_model().size();
  w->max_episode_ = episodes.empty() ? 0 : episodes.back().id;
  for (const EpisodeInfo& e : episodes) {
    if (e.finished && !e.deleted) w->last_ended_ = std::max(w->last_ended_, e.id);
  }
  // An episode the log left open continues; the recovered learner is in it too.
  if (!episodes.empty() && !episodes.back().finished && !episodes.back().deleted) {
    w->episode_ = episodes.back().id;
    w->episode_started_ = true;
  } else {
    w->episode_ = w->max_episode_ + 1;
  }
  return w;
}

int64_t LogWriter::Now() const {
  if (options_.clock) return options_.clock->NowMicros();
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

LogRecord LogWriter::Base(RecordKind kind) const {
  LogRecord r;
  r.kind = kind;
  r.episode = episode_;
  r.step = learner_->step();
  r.time_micros = Now();
  if (!episode_started_) r.mode = mode_;
  return r;
}

void LogWriter::Append(LogRecord record, uint64_t feedback_entry, AckCallback done) {
  const bool ends = record.ends_episode();
  const bool inside = record.in_episode();
  LogRecord noted;
  noted.kind = record.kind;
  noted.target = record.target;
  noted.seq = store_->Append(std::move(record), std::move(done));
  // The reward model only grows between events, except by a removal, which is
  // an event of its own; so the growth since the last event is this event's.
  const size_t size = learner_->reward_model().size();
  const size_t created = size > reward_size_ ? size - reward_size_ : 0;
  reward_size_ = size;
  anchors_.NoteApplied(noted, created, feedback_entry);
  if (inside) {
    episode_started_ = true;
    max_episode_ = std::max(max_episode_, episode_);
  }
  if (ends) {
    last_ended_ = episode_;
    episode_ = max_episode_ + 1;
    episode_started_ = false;
  }
  if (options_.snapshot_every > 0 && ++since_snapshot_ >= options_.snapshot_every)
    Snapshot();
}

void LogWriter::Frame(std::span<const double> raw, const learning::StepResult& s,
                      AckCallback done) {
  LogRecord r = Base(RecordKind::kFrame);
  r.step = s.step;
  if (s.time_micros != 0) r.time_micros = s.time_micros;
  r.raw.assign(raw.begin(), raw.end());
  r.transition = s.transition;
  r.previous = s.previous;
  r.state = s.state;
  r.reward = s.reward.value;
  r.reward_kind = s.reward.kind;
  r.final = s.episode_ended;
  r.action = s.action;
  r.source = s.source;
  r.outcome = s.outcome;
  Append(std::move(r), 0, std::move(done));
}

void LogWriter::Action(learning::ActionId action, learning::ActionSource source,
                       std::span<const float> probabilities, AckCallback done) {
  LogRecord r = Base(RecordKind::kAct);
  r.action = action;
  r.source = source;
  r.probabilities.assign(probabilities.begin(), probabilities.end());
  Append(std::move(r), 0, std::move(done));
}

void LogWriter::Feedback(bool positive, const learning::FeedbackResult& f,
                         AckCallback done) {
  LogRecord r = Base(positive ? RecordKind::kPraise : RecordKind::kScold);
  // The learner has already ended the episode; the record belongs to it.
  r.step = 0;
  r.outcome = positive ? learning::Outcome::kSuccess : learning::Outcome::kFailure;
  r.target = f.reward_entry;
  r.state = f.state;
  // The time the learner judged at, so a replay judges at it too.
  if (f.time_micros != 0) r.time_micros = f.time_micros;
  Append(std::move(r), f.reward_entry, std::move(done));
}

void LogWriter::EpisodeEnd(learning::Outcome outcome, AckCallback done) {
  LogRecord r = Base(RecordKind::kEndEpisode);
  r.outcome = outcome;
  Append(std::move(r), 0, std::move(done));
}

void LogWriter::EndingJudged(bool positive, const learning::FeedbackResult& f,
                             AckCallback done) {
  LogRecord r = Base(RecordKind::kJudgeEnding);
  r.mode.clear();
  r.outcome = positive ? learning::Outcome::kSuccess : learning::Outcome::kFailure;
  r.target = last_ended_;
  r.state = f.state;
  Append(std::move(r), f.reward_entry, std::move(done));
}

void LogWriter::Interrupt(AckCallback done) {
  Append(Base(RecordKind::kInterrupt), 0, std::move(done));
}

void LogWriter::RewardEntryRemoved(uint64_t id, AckCallback done) {
  LogRecord r = Base(RecordKind::kRemoveRewardEntry);
  r.target = id;
  r.anchor_seq = anchors_.AnchorFor(id);
  Append(std::move(r), 0, std::move(done));
}

Status LogWriter::EpisodeDeleted(uint64_t episode) {
  AIBO_ASSIGN_OR_RETURN(std::vector<EpisodeInfo> episodes, store_->Episodes());
  auto it = std::find_if(episodes.begin(), episodes.end(),
                         [&](const EpisodeInfo& e) { return e.id == episode; });
  if (it == episodes.end() || it->deleted) {
    return NotFoundError("episode " + std::to_string(episode) + " is not in the log");
  }
  if (episode == episode_ || !it->finished) {
    return FailedPreconditionError("episode " + std::to_string(episode) +
                                   " is in progress; end it before deleting it");
  }
  LogRecord r = Base(RecordKind::kDeleteEpisode);
  r.mode.clear();
  r.target = episode;
  return store_->Append(std::move(r)).get();
}

void LogWriter::AppendOutside(LogRecord record, AckCallback done) {
  record.mode.clear();
  store_->Append(std::move(record), std::move(done));
  if (options_.snapshot_every > 0 && ++since_snapshot_ >= options_.snapshot_every)
    Snapshot();
}

void LogWriter::ParamsChanged(const learning::LiveParams& params, AckCallback done) {
  LogRecord r = Base(RecordKind::kSetParams);
  r.payload = EncodeLiveParams(params);
  AppendOutside(std::move(r), std::move(done));
}

void LogWriter::DreamInstalled(const learning::DreamOptions& options, uint64_t upto_seq,
                               AckCallback done) {
  LogRecord r = Base(RecordKind::kDream);
  r.payload = EncodeDreamOptions(options);
  r.target = upto_seq;
  AppendOutside(std::move(r), std::move(done));
}

void LogWriter::Snapshot(AckCallback done) {
  storage::Snapshot s;
  s.covers_seq = store_->last_seq();
  s.config_hash = store_->config_hash();
  s.time_micros = Now();
  s.capture = learner_->CaptureState();
  s.anchors = anchors_.anchors();
  s.reward_entries = learner_->reward_model().List();
  since_snapshot_ = 0;
  store_->WriteSnapshot(
      std::move(s), done ? std::move(done) : [](const Status&) {});
}

}  // namespace aibo::storage
