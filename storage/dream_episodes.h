// Dream episodes: the stored experience as the dreamer replays it.
//
// DreamEpisodeBuilder turns log records, in sequence order, into
// learning::DreamEpisode values: each run of transitions from a start frame
// (an episode's first frame, or the first frame after an interruption - nothing
// is learnt across the gap) with the action each transition completed, the
// outcome and end time of the episode it belongs to and the mode it was
// recorded in. Runs without a transition are dropped; records of deleted
// episodes are skipped. CollectDreamEpisodes does this over a store's log.
// Not thread-safe (a builder); CollectDreamEpisodes may run on any thread (it
// reads through the store's own connection).
#ifndef AIBO_STORAGE_DREAM_EPISODES_H_
#define AIBO_STORAGE_DREAM_EPISODES_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <unordered_set>
#include <vector>

#include "common/status.h"
#include "learning/dreamer.h"
#include "storage/log_record.h"
#include "storage/store.h"

namespace aibo::storage {

class DreamEpisodeBuilder {
 public:
  explicit DreamEpisodeBuilder(std::unordered_set<uint64_t> deleted_episodes = {})
      : deleted_(std::move(deleted_episodes)) {}

  void Add(const LogRecord& record);
  // The episodes so far (an open episode's runs included, with outcome none).
  std::vector<learning::DreamEpisode> Finish();

 private:
  void CloseRun();
  void CloseEpisode(learning::Outcome outcome, int64_t end_micros);

  std::unordered_set<uint64_t> deleted_;
  std::vector<learning::DreamEpisode> done_;
  // The episode being read: its finished runs wait for its outcome.
  uint64_t episode_ = 0;
  std::string mode_;
  // Who chose the last action recorded: the next transition frame is its step.
  learning::ActionSource source_ = learning::ActionSource::kPolicy;
  std::vector<learning::DreamEpisode> runs_;
  std::optional<learning::DreamEpisode> run_;
};

// The episodes of records 1..upto_seq of `store`, without deleted ones (a
// deletion recorded after upto_seq included).
StatusOr<std::vector<learning::DreamEpisode>> CollectDreamEpisodes(const Store& store,
                                                                   uint64_t upto_seq);

// Where a replay finds the episodes a dream record ran over.
using DreamEpisodeSource =
    std::function<StatusOr<std::vector<learning::DreamEpisode>>(uint64_t upto_seq)>;

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_DREAM_EPISODES_H_
