// LearnerDriver: how the brain changes its learner. Every event that changes
// what the learner knows goes through here, so a driver backed by the
// experience store can log each one (the log is the truth); reads go straight
// to learner().
//
// Acknowledgements: each call that changes the learner takes `done`, which runs
// once the event is durable (OK) or cannot be (the store's error) - on the
// store's writer thread, or at once in the caller for a driver without a store.
// When the call itself returns an error, nothing was changed and `done` is not
// called. `done` may be empty.
//
// Not thread-safe: the brain's strand owns a driver (Exporter() is the
// exception, see there).
#ifndef AIBO_SERVER_LEARNER_DRIVER_H_
#define AIBO_SERVER_LEARNER_DRIVER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "learning/ambiguity.h"
#include "learning/dreamer.h"
#include "learning/learner_config.h"

namespace aibo::server {

// Called once with the commit result; see the acknowledgements above.
using DriverAck = std::function<void(const Status&)>;

// An episode as the experience log keeps it (numbered by the log, which need
// not match the learner's episode counter).
struct StoredEpisode {
  uint64_t id = 0;
  uint64_t transitions = 0;
  learning::Outcome outcome = learning::Outcome::kNone;
  bool finished = false;
  std::string mode;
  int64_t start_micros = 0;
  int64_t end_micros = 0;  // 0 while open
};

// What a dream replays: the stored episodes of records 1..upto_seq. `load` may
// be called on any thread and keeps what it reads alive by itself.
struct DreamSource {
  uint64_t upto_seq = 0;
  std::function<StatusOr<std::vector<learning::DreamEpisode>>()> load;
};

// Reads the stored episodes, oldest first, without deleted ones;
// FAILED_PRECONDITION when nothing is stored. May be called from any thread
// and keeps what it reads alive by itself.
using EpisodesFn = std::function<StatusOr<std::vector<StoredEpisode>>()>;

// Writes the log in `format` ("jsonl", "csv": one row per frame,
// "episodes_csv": one row per episode); INVALID_ARGUMENT for another format.
// May be called from any thread and keeps what it reads alive by itself.
using ExportFn = std::function<Status(std::string_view format, std::ostream* out)>;

// Reads the log's judged steps (storage/judged_steps.h) into `finder` and says
// how many it read and skipped. May be called from any thread and keeps what
// it reads alive by itself.
struct JudgedStepCount {
  uint64_t judgements = 0;
  uint64_t skipped = 0;  // in episodes recorded under another configuration
};
using JudgedStepsFn =
    std::function<StatusOr<JudgedStepCount>(learning::AmbiguityFinder* finder)>;

class LearnerDriver {
 public:
  virtual ~LearnerDriver() = default;

  // For reads (Q-values, Explain, the reward model). Changing the learner
  // through this reference bypasses the log; only the driver's methods may.
  virtual learning::Learner& learner() = 0;

  // As the Learner methods of the same names (see learner.h).
  virtual StatusOr<learning::StepResult> Observe(std::span<const double> raw,
                                                 DriverAck done) = 0;
  virtual Status ChooseInto(learning::Choice* choice, DriverAck done) = 0;
  virtual Status Act(learning::ActionId action, learning::ActionSource source,
                     DriverAck done) = 0;
  virtual StatusOr<learning::FeedbackResult> Feedback(bool positive, DriverAck done) = 0;
  virtual StatusOr<learning::FeedbackResult> JudgeEnding(bool positive,
                                                         DriverAck done) = 0;
  virtual Status EndEpisode(learning::Outcome outcome, DriverAck done) = 0;
  virtual Status Interrupt(DriverAck done) = 0;
  virtual Status RemoveRewardEntry(uint64_t id, DriverAck done) = 0;

  // What reads the stored episodes; never null.
  virtual EpisodesFn Episodes() const = 0;
  // Strikes a finished episode from the log and re-derives the learner without
  // it (blocking, durable on return). NOT_FOUND / FAILED_PRECONDITION (the
  // episode in progress, or nothing is stored) naming the episode.
  virtual Status DeleteEpisode(uint64_t id) = 0;
  // Null when nothing is stored.
  virtual ExportFn Exporter() const = 0;
  // Null when nothing is stored.
  virtual JudgedStepsFn JudgedSteps() const = 0;
  // Learner::SetLiveParams, recorded so recovery changes them at the same point.
  virtual Status SetParams(const learning::LiveParams& next, DriverAck done) = 0;

  // Dreaming. PrepareDream waits until every event so far is durable and says
  // what a dream started now replays; FAILED_PRECONDITION when nothing is
  // stored. InstallDream replaces the learner's table with a dream's (a dream
  // of `options` over PrepareDream's upto_seq, from the learner as it was then
  // and still is), records it so recovery reproduces it, and queues a snapshot
  // so that a restart need not dream again.
  virtual StatusOr<DreamSource> PrepareDream() = 0;
  virtual Status InstallDream(learning::QTable table,
                              const learning::DreamOptions& options, uint64_t upto_seq,
                              DriverAck done) = 0;
  virtual void SetMode(std::string_view mode) = 0;

  // Writes a snapshot of the learner; returns its id.
  virtual StatusOr<uint64_t> Snapshot() = 0;
  // Waits until every event so far is durable.
  virtual Status Flush() = 0;
  // "ok", "none" (nothing is stored) or the store's error.
  virtual std::string Health() const = 0;
};

// A driver without a store: events change the learner and are not kept.
StatusOr<std::unique_ptr<LearnerDriver>> MakeUnrecordedDriver(
    const learning::LearnerConfig& config, const learning::LearnerOptions& options);

using DriverFactory = std::function<StatusOr<std::unique_ptr<LearnerDriver>>(
    const learning::LearnerConfig&, const learning::LearnerOptions&)>;

}  // namespace aibo::server

#endif  // AIBO_SERVER_LEARNER_DRIVER_H_
