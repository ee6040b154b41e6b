// Brain: dreaming (offline mode) - starting, following and ending a dream.
#include <spdlog/spdlog.h>

#include <algorithm>

#include "common/quote.h"
#include "server/brain.h"
#include "server/dream_job.h"

namespace aibo::server {

Status Brain::RefuseWhileDreaming(const std::string& what) const {
  if (dream_ == nullptr) return Status::Ok();
  return FailedPreconditionError(what + ": dream " + std::to_string(dream_id_) +
                                 " is running on the learner; wait for it to end or "
                                 "cancel it (aiboctl dream cancel)");
}

Status Brain::StartDream(const DreamRequest& req, DreamObserver observer) {
  if (mode_ != Mode::kOffline) {
    return FailedPreconditionError("dreaming: aibod is in " +
                                   std::string(ModeName(mode_)) +
                                   " mode; dreams run in offline mode (aiboctl mode set "
                                   "offline)");
  }
  if (dream_ != nullptr) {
    return FailedPreconditionError("dreaming: dream " + std::to_string(dream_id_) +
                                   " is running; cancel it or wait for it to end");
  }
  learning::DreamOptions o = options_.dreaming;
  o.progress = nullptr;
  o.cancel = nullptr;
  o.filter = learning::EpisodeFilter{};
  if (req.sweeps > 0) {
    if (req.sweeps > 100000000) {
      return InvalidArgumentError("sweeps: at most 100000000, got " +
                                  std::to_string(req.sweeps));
    }
    o.max_passes = static_cast<int>(req.sweeps);
  }
  if (req.tolerance) o.tolerance = *req.tolerance;
  if (req.since_us != 0) o.filter.since_micros = req.since_us;
  for (int oc : req.outcomes) {
    if (oc < 0 || oc > static_cast<int>(learning::Outcome::kAborted)) {
      return InvalidArgumentError("outcomes: unknown outcome " + std::to_string(oc));
    }
    o.filter.outcomes.push_back(static_cast<learning::Outcome>(oc));
  }
  for (const std::string& m : req.modes) {
    StatusOr<Mode> mode = ModeFromName(m);
    if (!mode.ok())
      return InvalidArgumentError("modes: unknown mode '" + QuoteForError(m) + "'");
    o.filter.modes.push_back(m);
  }
  if (req.rbf) o.rbf = *req.rbf;
  if (!req.rbf_width.empty())
    o.rbf_width.assign(req.rbf_width.begin(), req.rbf_width.end());
  if (req.fading_memory) o.fading_memory = *req.fading_memory;
  if (req.model_replay) o.model_replay = *req.model_replay;
  if (req.threads > 0) o.threads = static_cast<int>(std::min<uint32_t>(req.threads, 64));
  learning::Learner& learner = driver_->learner();
  Status valid = learning::ValidateDreamOptions(learner.state_space(), o);
  if (!valid.ok()) return InvalidArgumentError(valid.message());
  std::unique_ptr<learning::DreamInputs> inputs;
  AIBO_RETURN_IF_ERROR(learner.CopyDreamInputs(&inputs));
  AIBO_ASSIGN_OR_RETURN(DreamSource source, driver_->PrepareDream());

  const uint64_t id = ++dream_id_;
  dream_fingerprint_ = learner.Fingerprint();
  dream_upto_ = source.upto_seq;
  dream_options_ = o;
  dream_observer_ = std::move(observer);
  dream_progress_ = std::make_unique<DreamJobProgress>();
  spdlog::info("dream {}: started over records 1..{} ({} passes at most{}{}{})", id,
               dream_upto_, o.max_passes, o.rbf ? ", RBF" : "",
               o.fading_memory ? ", fading memory" : "",
               o.model_replay ? ", model replay" : "");
  dream_ = std::make_unique<DreamJob>(
      std::move(inputs), std::move(source), o,
      [this, id](const DreamJobProgress& p) {
        boost::asio::post(strand_, [this, id, p] { OnDreamProgress(id, p); });
      },
      [this, id](StatusOr<learning::DreamResult> r) {
        auto shared = std::make_shared<StatusOr<learning::DreamResult>>(std::move(r));
        boost::asio::post(strand_,
                          [this, id, shared] { OnDreamDone(id, std::move(*shared)); });
      });
  return Status::Ok();
}

bool Brain::CancelDream() {
  if (dream_ == nullptr) return false;
  dream_->Cancel();
  return true;
}

DreamProgress Brain::DreamMessage() const {
  DreamProgress m;
  m.dream_id = dream_id_;
  if (dream_progress_ == nullptr) return m;
  const DreamJobProgress& p = *dream_progress_;
  const int limit = std::max(1, dream_options_.max_passes);
  m.phase = p.loaded ? "dreaming" : "loading";
  m.episodes = p.episodes;
  m.transitions = p.transitions;
  m.episodes_done = p.pass.episodes_done;
  m.episodes_total = p.episodes * static_cast<uint64_t>(limit);
  m.sweep = static_cast<uint32_t>(p.pass.pass);
  m.fraction = std::min(1.0, static_cast<double>(p.pass.pass) / limit);
  m.updates = p.pass.updates;
  m.max_change = p.pass.max_change;
  m.eta_s = p.pass.eta_seconds;
  return m;
}

void Brain::OnDreamProgress(uint64_t id, const DreamJobProgress& p) {
  if (id != dream_id_ || dream_ == nullptr) return;
  *dream_progress_ = p;
  DreamProgress m = DreamMessage();
  if (dream_observer_) dream_observer_(m);
  Publish(DreamingChanged{m.fraction, m.sweep, m.updates, m.max_change, m.eta_s, m.phase,
                          false, false, id});
}

void Brain::EndDream(DreamProgress last) {
  last.done = true;
  spdlog::info("dream {}: {}{}{}", last.dream_id, last.phase,
               last.message.empty() ? "" : ": ", last.message);
  if (dream_observer_) dream_observer_(last);
  dream_observer_ = nullptr;
  Publish(DreamingChanged{last.fraction, last.sweep, last.updates, last.max_change, 0,
                          last.phase, true, last.installed, last.dream_id});
}

void Brain::OnDreamDone(uint64_t id, StatusOr<learning::DreamResult> r) {
  if (id != dream_id_ || dream_ == nullptr) return;
  dream_.reset();  // its thread has delivered this and is ending
  DreamProgress last = DreamMessage();
  if (!r.ok()) {
    const bool cancelled = r.status().code() == StatusCode::kCancelled;
    last.phase = cancelled ? "cancelled" : "failed";
    last.message = cancelled ? "cancelled; the table is unchanged"
                             : r.status().ToString() + "; the table is unchanged";
    EndDream(std::move(last));
    return;
  }
  last.sweep = static_cast<uint32_t>(r->passes);
  last.updates = r->updates;
  last.planning_updates = r->planning_updates;
  last.max_change = r->max_change;
  last.converged = r->converged;
  last.episodes = r->episodes;
  last.transitions = r->transitions;
  last.eta_s = 0;
  last.fraction = 1;
  if (r->episodes == 0) {
    last.phase = "empty";
    last.message =
        "no stored episode matched, so there was nothing to dream over; "
        "the table is unchanged";
    EndDream(std::move(last));
    return;
  }
  if (driver_->learner().Fingerprint() != dream_fingerprint_) {
    last.phase = "failed";
    last.message =
        "the learner changed while dreaming; the dream's table was not "
        "installed";
    EndDream(std::move(last));
    return;
  }
  const uint64_t states = r->table.num_states();
  Status s = driver_->InstallDream(
      std::move(r->table), dream_options_, dream_upto_,
      OnCommit([this, last, states](const Status& c) mutable {
        last.installed = c.ok();
        last.phase = c.ok() ? "installed" : "failed";
        last.message =
            c.ok() ? "the table (" + std::to_string(states) +
                         " states) replaced the live one"
                   : "installed, but the store could not record it: " + c.ToString();
        EndDream(std::move(last));
      }));
  if (!s.ok()) {
    last.phase = "failed";
    last.message = s.ToString() + "; the table is unchanged";
    EndDream(std::move(last));
  }
}

}  // namespace aibo::server
