// Judged steps: the praise and scolding in the experience log that became
// final evidence, as learning::AmbiguityFinder reads them - the transition each
// judged (the keys the recording learner computed), the raw values of the
// frame it judged and of the frame before, and its episode's actions.
//
// JudgedStepReader turns log records, in sequence order, into finder calls:
// Add for each praise or scolding that recorded an entry and for each
// judgement of an ending the robot reached itself, Forget for a removed entry.
// Records of skipped episodes (deleted ones, and those recorded under another
// configuration, whose state keys belong to another state space) are passed
// over and their judgements counted. CollectJudgedSteps does this over a
// store's log. Not thread-safe (a reader); CollectJudgedSteps may run on any
// thread (it reads through the store's own connection).
#ifndef AIBO_STORAGE_JUDGED_STEPS_H_
#define AIBO_STORAGE_JUDGED_STEPS_H_

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/status.h"
#include "learning/ambiguity.h"
#include "storage/log_record.h"
#include "storage/store.h"

namespace aibo::storage {

struct JudgedStepStats {
  uint64_t judgements = 0;  // handed to the finder
  uint64_t skipped = 0;     // in skipped episodes
};

class JudgedStepReader {
 public:
  // REQUIRES: `finder` outlives the reader; `actions` is the action set the
  // log's (unskipped) records were made with.
  JudgedStepReader(learning::AmbiguityFinder* finder, learning::ActionSet actions,
                   std::unordered_set<uint64_t> skipped_episodes = {});

  // The finder's error (a frame that does not fit the state space), naming the
  // record; the reader stays usable.
  Status Add(const LogRecord& record);
  const JudgedStepStats& stats() const { return stats_; }

 private:
  // What the episode being read has shown so far.
  struct Episode {
    uint64_t id = 0;
    std::vector<double> raw, previous_raw;  // the last frame and the one before
    learning::TransitionKey key;            // what feedback now would judge
    std::vector<learning::ActionId> history;
    bool acting = false;  // an action committed and not yet completed by a frame
  };
  struct Ending {
    uint64_t episode = 0;
    learning::JudgedStep step;
  };
  Status Judge(const LogRecord& record, bool positive, const Episode& e);

  learning::AmbiguityFinder* finder_;
  learning::ActionSet actions_;
  std::unordered_set<uint64_t> skipped_;
  Episode episode_;
  std::optional<Ending> ending_;  // the last episode the robot ended itself
  std::unordered_map<uint64_t, learning::TransitionKey> entries_;  // id -> key judged
  JudgedStepStats stats_;
};

// Reads the whole log of `store` into `finder`, skipping deleted episodes and
// those recorded under a configuration other than the store's.
StatusOr<JudgedStepStats> CollectJudgedSteps(const Store& store,
                                             learning::AmbiguityFinder* finder);

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_JUDGED_STEPS_H_
