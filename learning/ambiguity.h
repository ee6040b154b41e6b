// Ambiguity: final entries the person judged both ways - praised after one
// action history and scolded after another - which the robot cannot learn,
// because its sensors and bins cannot tell the two situations apart (a rule
// "sit when the ball is nearer than 450 mm" over a Distance bin of 300-499).
//
// AmbiguityFinder reads the judged steps (each praise or scolding that became
// final evidence, with the raw sensor values it judged and its episode's
// actions) one by one and reports, per entry judged both ways, the decoded
// state, an example praised and an example scolded history, and for each
// sensor whether its raw values separate the praised judgements from the
// scolded ones; the best-separating sensor comes with a suggested bin edge
// between the two groups. When none separates, the difference is in something
// the sensors do not see, or the person was inconsistent.
//
// Bounded: per judged key (state or transition) the finder keeps two counts,
// the lowest and highest raw value of every sensor per verdict, and one
// example history per verdict of at most kMaxHistory actions (the last ones);
// at most kMaxKeys keys are tracked, and judgements of further keys are only
// counted (untracked()). So a long log costs memory in the number of final
// entries, never in the number of judgements.
//
// No I/O. Not thread-safe: one owner at a time.
#ifndef AIBO_LEARNING_AMBIGUITY_H_
#define AIBO_LEARNING_AMBIGUITY_H_

#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/status.h"
#include "learning/actions.h"
#include "learning/reward_model.h"
#include "learning/state_space.h"

namespace aibo::learning {

// One praise or scolding that became final evidence.
struct JudgedStep {
  TransitionKey key;  // what the feedback judged (as the learner recorded it)
  bool positive = false;
  uint64_t episode = 0;  // where it was given, for the person to look up
  // The frame it judged, in the state space's sensor order.
  std::vector<double> raw;
  // The frame before it in the episode (in sensor order), or empty.
  std::vector<double> previous_raw;
  // The episode's actions up to the judgement, oldest first.
  std::vector<ActionId> history;
};

// How one sensor's raw values lie in the praised and the scolded judgements.
struct SensorSeparation {
  enum class Order : uint8_t {
    kNone = 0,          // the groups overlap (or the values are equal)
    kPraisedBelow = 1,  // every praised value is below every scolded one
    kPraisedAbove = 2,  // every praised value is above every scolded one
  };
  int sensor = 0;  // index in the state space
  std::string name;
  bool previous_frame = false;  // values of the frame before the judged one
  double praised_min = 0, praised_max = 0;
  double scolded_min = 0, scolded_max = 0;
  Order order = Order::kNone;
  // When separating: the midpoint of the closest praised and scolded values.
  double edge = 0;
  // When separating: the gap between the groups over the sensor's configured
  // range (its observed range for a discretizer without one); 0 otherwise.
  double margin = 0;
  bool separates() const { return order != Order::kNone; }
};

struct JudgedHistory {
  uint64_t episode = 0;
  std::vector<ActionId> actions;  // oldest first; at most kMaxHistory, the last ones
};

struct AmbiguityReport {
  RewardEntry entry;             // as the reward model holds it now
  bool decoded = false;          // false: a hashed state space, bins and memory unknown
  std::vector<int> bins;         // of entry.key.state, per sensor
  std::vector<ActionId> memory;  // newest first; empty slots omitted
  uint32_t praised = 0;          // judgements read of each verdict
  uint32_t scolded = 0;
  JudgedHistory praised_history;  // the latest of each
  JudgedHistory scolded_history;
  // Every sensor of the judged frame, then (when every judgement had one)
  // every sensor of the frame before.
  std::vector<SensorSeparation> sensors;
  int best = -1;     // index into sensors of the widest separation; -1: none separates
  std::string text;  // for a person to read
};

class AmbiguityFinder {
 public:
  static constexpr size_t kMaxKeys = 65536;
  static constexpr size_t kMaxHistory = 16;

  // Judgements are grouped as the reward model with `options` files final
  // entries (by state, or by transition). REQUIRES: num_sensors >= 0.
  AmbiguityFinder(const RewardOptions& options, int num_sensors);

  // Counts one judgement. INVALID_ARGUMENT, naming the episode, when raw (or a
  // non-empty previous_raw) does not hold num_sensors finite values; nothing
  // is counted then.
  Status Add(const JudgedStep& step);
  // Forgets the judgements of key's entry (it was removed; later ones start afresh).
  void Forget(const TransitionKey& key);

  // The entries of `model` judged both ways, oldest entry first. Keys the
  // model holds no final entry for (removed, or never recorded) are left out.
  // REQUIRES: `space` has the finder's num_sensors sensors.
  std::vector<AmbiguityReport> Reports(const StateSpace& space,
                                       const RewardModel& model) const;

  uint64_t judgements() const { return judgements_; }
  uint64_t untracked() const { return untracked_; }

 private:
  struct Range {
    double min = std::numeric_limits<double>::infinity();
    double max = -std::numeric_limits<double>::infinity();
  };
  struct Side {
    uint32_t count = 0;
    std::vector<Range> raw;       // per sensor
    std::vector<Range> previous;  // per sensor; kept while every step had one
    uint32_t with_previous = 0;
    JudgedHistory example;
  };
  struct Tracked {
    TransitionKey key;
    Side praised, scolded;
  };

  Status Check(const std::vector<double>& values, uint64_t episode,
               const char* which) const;

  RewardModel keyer_;  // empty: files keys as the learner's model does
  int num_sensors_;
  std::unordered_map<uint64_t, Tracked> tracked_;  // by final key hash
  uint64_t judgements_ = 0;
  uint64_t untracked_ = 0;
};

// How sensor values separate into the praised and the scolded group: the
// order, edge and margin of `s` from its four extremes and `scale` (the
// sensor's range; <= 0: the values' own range).
void Separate(double scale, SensorSeparation* s);

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_AMBIGUITY_H_
