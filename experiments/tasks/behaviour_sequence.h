// The thesis's behaviour-sequence task (section 5.3) as a small tabular world,
// run in-process against any Learner: the only sensor is "pink ball seen".
//  - no ball:   Stand, Search, Turn left, Turn left, Turn left -> praise
//  - ball seen: Walk backward, Turn right, Walk backward, Turn right, Sing -> praise
//  - the ball appears after Stand, Search: the second pattern from there.
// The protocol: taught examples (remote control + praise), then autonomous
// episodes with final feedback only (praise on completion, scolding on the
// first wrong action), then a greedy read-out of every pattern.
// No I/O; a Reporter callback sees each episode. Not thread-safe.
#ifndef AIBO_EXPERIMENTS_TASKS_BEHAVIOUR_SEQUENCE_H_
#define AIBO_EXPERIMENTS_TASKS_BEHAVIOUR_SEQUENCE_H_

#include <functional>
#include <string>
#include <vector>

#include "common/status.h"
#include "learning/learner.h"

namespace aibo::tasks {

struct SequenceEpisode {
  std::string name;
  int ball_from;  // the ball is seen from this step on (a large value: never)
  std::vector<learning::ActionId> wanted;
};

// The three episode kinds of the task, in teaching order.
std::vector<SequenceEpisode> BehaviourSequenceEpisodes();

enum class Phase { kTeach, kAutonomous };

struct EpisodeReport {
  Phase phase;
  const SequenceEpisode* episode;
  std::vector<learning::ActionId> performed;
  bool success;
};
using Reporter = std::function<void(const EpisodeReport&)>;

struct ProtocolOptions {
  int taught = 5;
  int autonomous = 10;
  Reporter reporter;  // may be empty
};

struct ProtocolResult {
  int autonomous_successes = 0;
  // Per episode kind: whether the greedy policy performs it exactly (the wanted
  // action strictly best at every step), and what it would do.
  std::vector<bool> greedy_ok;
  std::vector<std::vector<learning::ActionId>> greedy_actions;
  bool all_patterns() const;
};

// Runs the protocol on `learner`, which must have been built from
// learning::BehaviourSequenceConfig() (one sensor, Pink_Ball). INTERNAL when the
// learner refuses an event the protocol relies on.
StatusOr<ProtocolResult> RunBehaviourSequence(learning::Learner& learner,
                                              const ProtocolOptions& options);

}  // namespace aibo::tasks

#endif  // AIBO_EXPERIMENTS_TASKS_BEHAVIOUR_SEQUENCE_H_
