// The sweeps of a dream over its Work (learning/dreamer.h): the batch passes,
// in which every episode is replayed by SARSA(lambda) against the table as it
// stood at the start of the pass and each (state, action) pair moves by the
// (kernel-weighted) average of the changes; and prioritized sweeping over a
// count-based model of the recorded transitions. Results do not depend on the
// thread count. One BatchPasses per dream; not thread-safe itself.
#ifndef AIBO_LEARNING_DETAIL_DREAM_SWEEPING_H_
#define AIBO_LEARNING_DETAIL_DREAM_SWEEPING_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "learning/detail/dream_work.h"
#include "learning/dreamer.h"
#include "learning/learner_config.h"

namespace aibo::learning::detail {

class BatchPasses {
 public:
  // Precomputes what every pass shares (with `generalize`, the weighted visit
  // counts of the generalization). REQUIRES: w and params outlive it; w was
  // flattened, and generalized when `generalize`.
  BatchPasses(const Work& w, const TdParams& params, bool generalize, int threads);

  // One pass over *values (w.keys.size() * w.n of them). False when
  // options.cancel was set, leaving *values as it was; otherwise sets
  // *max_change to the largest change of a value.
  bool Run(const DreamOptions& options, std::vector<float>* values, double* max_change);

 private:
  struct Trace {
    uint32_t local;
    uint8_t action;
    float trace;
  };
  // A worker's buffers for one episode.
  struct Scratch {
    std::vector<float> q;
    std::vector<Trace> traces;
  };

  void ReplayEpisode(size_t e, const float* v, Scratch* s, float* change) const;
  double visits(size_t entry) const {
    return static_cast<double>(w_.entry_begin[entry + 1] - w_.entry_begin[entry]);
  }
  // Pairs of states past the visited ones have no entries at all.
  bool visited_pair(size_t entry) const {
    return entry < w_.visited * w_.n && w_.entry_begin[entry + 1] > w_.entry_begin[entry];
  }

  const Work& w_;
  const TdParams& params_;
  const bool generalize_;
  const int threads_;
  const size_t num_episodes_;
  const size_t states_;
  const size_t episode_chunks_;
  const size_t state_chunks_;
  const size_t visited_chunks_;
  std::vector<float> change_;  // slot i always holds the same pair's change
  std::vector<double> sum_;    // generalization: each visited pair's total change
  std::vector<double> chunk_max_;
  std::vector<Scratch> scratch_;  // per worker
  std::vector<double> den_;       // generalization: weighted visits per pair
};

// Count-based model of the recorded transitions for prioritized sweeping.
struct Model {
  struct Edge {
    uint32_t to;
    float reward;
    bool final;
    double probability;
  };
  std::vector<uint32_t> pair_state;  // per modelled (state, action) pair
  std::vector<uint8_t> pair_action;
  std::vector<uint32_t> edge_begin;  // size pairs + 1
  std::vector<Edge> edges;
  std::vector<uint32_t> pred_begin;  // per dense state: pairs that lead to it
  std::vector<uint32_t> preds;
};

// Runs f(worker, chunk) for chunk in [0, chunks) on `threads` workers (the

// The model of the transitions in `w`.
Model BuildModel(const Work& w);

// Prioritized sweeping over `m` on *values (n actions a state), at most
// o.planning_updates backups; returns the backups made.
uint64_t Sweep(const Model& m, const TdParams& p, const DreamOptions& o, int n,
               std::vector<float>* values);

}  // namespace aibo::learning::detail

#endif  // AIBO_LEARNING_DETAIL_DREAM_SWEEPING_H_
