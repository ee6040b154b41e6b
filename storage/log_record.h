// LogRecord: one learner event in the experience log, the store's source of truth.
//
// Every call that changes what a learner knows is one record, in the order it was
// made, numbered by a sequence number the store assigns. Replaying the records in
// sequence order through the Learner methods they name rebuilds the learner bit
// for bit (see replay.h). Frames keep the raw sensor values as read, so the log
// can be re-derived under another discretization or memory length.
// A plain value; safe to copy between threads.
#ifndef AIBO_STORAGE_LOG_RECORD_H_
#define AIBO_STORAGE_LOG_RECORD_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "learning/learner.h"
#include "learning/learner_config.h"

namespace aibo::storage {

enum class RecordKind : uint8_t {
  kFrame = 1,              // Observe(raw): a transition, or a start frame
  kAct = 2,                // Act(action, source)
  kPraise = 3,             // Praise()
  kScold = 4,              // Scold()
  kEndEpisode = 5,         // EndEpisode(outcome)
  kInterrupt = 6,          // Interrupt(): the robot was lost
  kRemoveRewardEntry = 7,  // RemoveRewardEntry(target)
  kDeleteEpisode = 8,      // the episode `target` is struck from the log
  kSetParams = 9,          // SetLiveParams(payload): alpha, gamma, lambda, beta...
  kDream = 10,             // a dream (options in payload) over records 1..target,
                           // its table installed (ReplaceTable)
  kJudgeEnding = 11,       // JudgeEnding(outcome == kSuccess) of the log episode
                           // `target`, which the robot ended itself
};
std::string_view RecordKindName(RecordKind kind);
StatusOr<RecordKind> RecordKindFromName(std::string_view name);

struct LogRecord {
  uint64_t seq = 0;  // assigned by Store::Append
  RecordKind kind = RecordKind::kFrame;
  uint64_t episode = 0;  // the log's episode number (see LogWriter), not the learner's
  uint32_t step = 0;     // transitions so far in the episode (frames)
  int64_t time_micros = 0;
  std::string mode;  // daemon mode; recorded on an episode's first record only

  // kFrame: what Observe was given and what it did.
  std::vector<double> raw;  // in the config's sensor order
  bool transition = false;  // false: the frame only set a state
  uint64_t previous = 0;
  uint64_t state = 0;
  double reward = 0;
  learning::RewardKind reward_kind = learning::RewardKind::kNone;
  bool final = false;

  // kAct (and the action a frame's transition completed).
  learning::ActionId action = learning::ActionId::kDoNothing;
  learning::ActionSource source = learning::ActionSource::kPolicy;
  std::vector<float> probabilities;  // policy choices: per enabled action

  // kEndEpisode, kPraise, kScold, final frames.
  learning::Outcome outcome = learning::Outcome::kNone;

  // kRemoveRewardEntry: the entry id; kDeleteEpisode: the episode; kPraise and
  // kScold: the entry the feedback recorded; kJudgeEnding: the episode judged.
  uint64_t target = 0;
  // kRemoveRewardEntry: the record that created the entry, so a re-derivation
  // under another discretization removes the same experience (0: unknown).
  uint64_t anchor_seq = 0;

  // kSetParams, kDream: the parameters / dream options (record_payload.h).
  std::string payload;

  // Set by the store's reader when a stored field does not decode (a blob of
  // a length no value fits, a number outside its enum): what is wrong, with
  // the other fields as far as they decoded. Empty for a sound record.
  std::string damage;

  // False for the records that change the learner outside any episode: they
  // open no episode, and deleting the episode they were made during leaves them.
  // A judgement of an ending is made during the next episode but belongs to the
  // one it judges (`target`): deleting that one strikes it too (see replay.h).
  bool in_episode() const {
    return kind != RecordKind::kDeleteEpisode && kind != RecordKind::kSetParams &&
           kind != RecordKind::kDream && kind != RecordKind::kJudgeEnding;
  }

  // True for the records that close their episode.
  bool ends_episode() const {
    return kind == RecordKind::kEndEpisode || kind == RecordKind::kPraise ||
           kind == RecordKind::kScold || (kind == RecordKind::kFrame && final);
  }
};

// The stored integer forms of the enums, checked: INVALID_ARGUMENT naming the
// field and the value when it is not one of the enum's.
StatusOr<RecordKind> RecordKindFromInt(int64_t value);
StatusOr<learning::ActionId> RecordActionFromInt(int64_t value);
StatusOr<learning::ActionSource> RecordSourceFromInt(int64_t value);
StatusOr<learning::Outcome> RecordOutcomeFromInt(int64_t value);
StatusOr<learning::RewardKind> RecordRewardKindFromInt(int64_t value);

// Whether `record` can be replayed by a learner built from `config` at all:
// DATA_LOSS naming the record (seq and kind) and what is wrong for a record
// the reader marked damaged, a frame whose values are not one finite number
// per sensor of the config, or an action (an act, or the action a frame's
// transition completed) the config does not enable, or a parameter or dream
// payload that does not decode (record_payload.h). Such a record was never
// written by a learner under any config the store accepts (the sensors and
// actions cannot change), so it is damage, not a re-derivation's refusal.
// Pure; thread-safe.
Status CheckRecord(const LogRecord& record, const learning::LearnerConfig& config);

}  // namespace aibo::storage

#endif  // AIBO_STORAGE_LOG_RECORD_H_
