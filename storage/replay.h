// Replay: feeding logged events back through a learner, the one path that both
// recovery and tests use.
//
// Replay calls the Learner method each record names, in the order given: a
// parameter record calls SetLiveParams, a dream record runs the same dream
// again (a dream is deterministic) and installs its table. Under
// the configuration the records were made with, every call succeeds and the
// learner ends bit for bit where the recording learner was. Under another
// configuration (a re-derivation) a call may be refused - e.g. an action after
// an episode that now ended earlier - and is then skipped and counted.
// Not thread-safe (the learner is not); one Replayer per learner.
#ifndef AIBO_STORAGE_REPLAY_H_
#define AIBO_STORAGE_REPLAY_H_

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <unordered_set>

#include "common/status.h"
#include "learning/clock.h"
#include "learning/learner.h"
#include "storage/dream_episodes.h"
#include "storage/log_record.h"

namespace aibo::storage {

struct ReplayStats {
  uint64_t applied = 0;
  uint64_t skipped = 0;    // refused by the learner (re-derivation only)
  uint64_t deleted = 0;    // records of deleted episodes
  std::string first_skip;  // why the first skipped record was refused
};

// Tracks, across a replay, which record created each reward entry, so removals
// can be mapped onto the entries of a learner with another state space.
class Replayer {
 public:
  // REQUIRES: learner outlives the Replayer. `deleted_episodes` are skipped,
  // and so are the judgements of their endings (kJudgeEnding naming one).
  Replayer(learning::Learner* learner,
           std::unordered_set<uint64_t> deleted_episodes = {});

  // Applies one record. With `strict`, a refusal is returned as DATA_LOSS naming
  // the record; otherwise it is counted in stats() and OK is returned.
  Status Apply(const LogRecord& record, bool strict);
  Status ApplyAll(std::span<const LogRecord> records, bool strict);

  // Where a dream record finds the episodes it dreamt over (records 1..target);
  // without one a dream record is refused (FAILED_PRECONDITION).
  void set_dream_source(DreamEpisodeSource source) { dream_source_ = std::move(source); }
  // The learner's clock, shown each record's time before the record is
  // applied (not owned; null: the learner reads its own clock).
  void set_clock(learning::ReplayClock* clock) { clock_ = clock; }

  const ReplayStats& stats() const { return stats_; }
  // Reward entry id -> seq of the record that created it, for entries created
  // during this replay or seeded by SetAnchors. Key 0 holds the next entry id
  // the model will assign (ids are handed out in order, one per new entry).
  const std::unordered_map<uint64_t, uint64_t>& anchors() const { return anchors_; }
  void SetAnchors(std::unordered_map<uint64_t, uint64_t> anchors);

  // For the live path (LogWriter): notes that `record`, already applied to the
  // learner outside the Replayer, grew the reward model by `created` entries
  // (praise and scolding: the entry is `feedback_entry`).
  void NoteApplied(const LogRecord& record, size_t created, uint64_t feedback_entry);

  // The anchor to store with a removal of `entry_id` (0 when unknown).
  uint64_t AnchorFor(uint64_t entry_id) const;

 private:
  Status Call(const LogRecord& record);

  learning::Learner* learner_;
  std::unordered_set<uint64_t> deleted_;
  std::unordered_map<uint64_t, uint64_t> anchors_;    // entry id -> creating seq
  std::unordered_map<uint64_t, uint64_t> by_anchor_;  // creating seq -> entry id
  uint64_t next_id_ = 1;  // mirrors the reward model's id counter
  DreamEpisodeSource dream_source_;
  learning::ReplayClock* clock_ = nullptr;
  ReplayStats stats_;
};

// A fresh Replayer over `records`, strict; episodes deleted by any of the
// records are skipped (as recovery does), and dream records dream over the
// episodes among `records`. `clock`, when the learner reads it, is shown each
// record's time (Replayer::set_clock).
Status ReplayInto(learning::Learner* learner, std::span<const LogRecord> records,
                  learning::ReplayClock* clock = nullptr);

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_REPLAY_H_
