// Dreamer: offline learning over stored episodes (the thesis's "dreaming" mode,
// section 4.3.3), with the generalizations that were too slow to run online.
//
// A dream replays the recorded episodes with SARSA(lambda) over the recorded
// actions, in passes, until the largest change of a pass falls below a tolerance
// or a pass limit is reached. Every raw frame is re-encoded with the memory of
// the recorded actions and every transition's reward is looked up in the
// *current* reward model, so rewards learnt later reach earlier episodes.
//
// Each pass is a batch update: every episode is replayed against the table as it
// stood at the start of the pass, and the change an entry receives is the
// average of the changes the episodes made to it. That makes the result
// independent of episode order and of how the episodes are split between
// threads, and keeps a state that starts every episode from moving by the sum of
// thousands of steps. Optionally the average also draws on similar states:
//  - RBF generalization (thesis section 3.3.3): neighbouring bins along each
//    continuous sensor, weighted by a Gaussian whose width is set per sensor, so
//    states never visited but near visited ones get sensible values. Bins of
//    discrete sensors (integer, value map), of masked sensors and of sensors that
//    gate a mask are never blended. The kernel is separable along the axes
//    (neighbours differ in one sensor), not the full product that made the
//    thesis's offline learning so slow (section 7.2).
//  - fading short-term memory (section 7.2): states whose memory differs only in
//    the oldest `fading_slots` slots (over the actions seen in the episodes, or
//    empty), weighted by fading_decay^(M - slot) so that older differences count
//    less.
// A visited (state, action) pair moves by the weighted average of its own and
// its neighbours' changes; a pair no episode visits takes the weighted average
// of its visited neighbours' values (their visits times the kernel weight), so
// it follows what they are worth rather than how far they moved.
// After the passes, optional model-based replay: a count-based model of
// (state, action) -> (next state, reward) built from the recorded transitions is
// swept in order of the size of the change (prioritized sweeping), so a reward
// seen once reaches the actions that lead to it without the robot repeating them.
//
// A dream works on a copy: `start` is never modified, and the caller installs
// DreamResult::table (TdLearner::ReplaceTable) when it is done. Same inputs and
// options give a bit-identical table whatever the thread count.
// Thread-safety: Dream is a free function; concurrent dreams are safe as long as
// their inputs are not being modified. It calls `progress` on the calling thread.
#ifndef AIBO_LEARNING_DREAMER_H_
#define AIBO_LEARNING_DREAMER_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "common/status.h"
#include "learning/learner.h"
#include "learning/learner_config.h"
#include "learning/q_table.h"
#include "learning/reward_model.h"
#include "learning/state_space.h"

namespace aibo::learning {

// One transition of a stored episode: the action taken and the frame observed
// after it (raw values in the state space's sensor order).
struct DreamStep {
  std::vector<double> raw;
  ActionId action = ActionId::kDoNothing;
  // Who chose the action: a person's command is judged as the live learner
  // judges it (RewardOptions::finals_judge_commands).
  ActionSource source = ActionSource::kPolicy;
};

// A stored episode as the daemon converts it from the experience log.
struct DreamEpisode {
  std::vector<double> start_raw;  // the episode's first frame
  std::vector<DreamStep> steps;
  Outcome outcome = Outcome::kNone;
  int64_t end_time_micros = 0;
  std::string mode;  // daemon mode the episode was recorded in
};

// Which episodes a dream replays. Empty lists select everything.
struct EpisodeFilter {
  int64_t since_micros = std::numeric_limits<int64_t>::min();  // by end time
  std::vector<Outcome> outcomes;
  std::vector<std::string> modes;

  bool Matches(const DreamEpisode& episode) const;
};

struct DreamProgress {
  int pass = 0;              // passes completed
  size_t episodes_done = 0;  // episodes replayed so far, over all passes
  uint64_t updates = 0;      // SARSA(lambda) updates so far
  double max_change = 0;     // largest change of a Q-value in the last pass
  double eta_seconds = 0;    // to the pass limit, at the pace so far
};

struct DreamOptions {
  int max_passes = 50;
  double tolerance = 1e-4;  // stop when no Q-value changed more in a pass
  bool rbf = false;
  // Gaussian width (standard deviation) per sensor, in bins; empty means 1 for
  // every continuous sensor. Entries for discrete sensors are ignored; 0 turns
  // blending off for that sensor. Neighbours lie within 2 * ceil(2 * width)
  // bins (the kernel is a Gram matrix of Gaussian features: see
  // detail/dream_kernels.cc).
  std::vector<double> rbf_width;
  bool fading_memory = false;
  double fading_decay = 0.5;  // in (0, 1]
  int fading_slots = 1;       // how many of the oldest memory slots may differ
  bool model_replay = false;
  int planning_updates = 10000;  // prioritized sweeping backups after the passes
  int threads = 0;               // 0: std::thread::hardware_concurrency()
  EpisodeFilter filter;
  std::function<void(const DreamProgress&)> progress;  // after every pass
  const std::atomic<bool>* cancel = nullptr;           // not owned
};

// What a dream starts from, copied out of a learner (Learner::CopyDreamInputs).
struct DreamInputs {
  StateSpace space;
  RewardModel reward;
  TdParams params;
  QTable table;
};

struct DreamResult {
  QTable table;
  size_t episodes = 0;       // episodes that passed the filter
  uint64_t transitions = 0;  // their transitions
  int passes = 0;
  bool converged = false;  // the last pass changed less than the tolerance
  uint64_t updates = 0;    // SARSA(lambda) updates
  uint64_t planning_updates = 0;
  double max_change = 0;  // of the last pass
  size_t states = 0;      // states the dream worked on (visited + neighbours)
  double seconds = 0;
};

// INVALID_ARGUMENT naming the option that is out of range for `space`.
Status ValidateDreamOptions(const StateSpace& space, const DreamOptions& options);

// Dreams over `episodes` starting from `start` (typically the live learner's
// table). `space` encodes the frames (it is copied: encoding updates counters);
// `reward` gives every transition's reward; `params` gives alpha, gamma, lambda
// and the trace options (the algorithm is always SARSA(lambda): it evaluates the
// recorded actions, where Watkins Q(lambda) would cut its traces at every
// exploratory one).
// A dream over no episodes (none given, or none left by the filter) is a no-op:
// OK with a copy of `start` and 0 updates.
// INVALID_ARGUMENT on bad options, a table whose action count is not the space's,
// or an episode with a wrong sensor count, a non-finite value or an action not
// enabled (the message names the episode and step). CANCELLED when *cancel was
// set; `start` is unchanged in every case.
StatusOr<DreamResult> Dream(const StateSpace& space, const RewardModel& reward,
                            const TdParams& params, const QTable& start,
                            std::span<const DreamEpisode> episodes,
                            const DreamOptions& options);
// The same over inputs copied from a learner.
StatusOr<DreamResult> Dream(const DreamInputs& inputs,
                            std::span<const DreamEpisode> episodes,
                            const DreamOptions& options);

}  // namespace aibo::learning

#endif  // AIBO_LEARNING_DREAMER_H_
