#include "learning/dreamer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "learning/detail/dream_encoding.h"
#include "learning/detail/dream_kernels.h"
#include "learning/detail/dream_sweeping.h"
#include "learning/detail/dream_work.h"

namespace aibo::learning {
namespace {

using detail::Cancelled;

Status CheckOptions(const StateSpace& space, const TdParams& p, const QTable& start,
                    const DreamOptions& o) {
  if (start.num_actions() != space.actions().size()) {
    return InvalidArgumentError("start table has " + std::to_string(start.num_actions()) +
                                " actions but the state space has " +
                                std::to_string(space.actions().size()));
  }
  if (!(p.alpha > 0 && p.alpha <= 1)) {
    return InvalidArgumentError("td.alpha must be in (0, 1]");
  }
  if (!(p.gamma >= 0 && p.gamma <= 1) || !(p.lambda >= 0 && p.lambda <= 1)) {
    return InvalidArgumentError("td.gamma and td.lambda must be in [0, 1]");
  }
  return ValidateDreamOptions(space, o);
}

}  // namespace

Status ValidateDreamOptions(const StateSpace& space, const DreamOptions& o) {
  if (o.max_passes < 0) return InvalidArgumentError("max_passes must be >= 0");
  if (!(o.tolerance >= 0)) return InvalidArgumentError("tolerance must be >= 0");
  if (o.threads < 0) return InvalidArgumentError("threads must be >= 0");
  if (o.planning_updates < 0) {
    return InvalidArgumentError("planning_updates must be >= 0");
  }
  if (!o.rbf_width.empty() &&
      o.rbf_width.size() != static_cast<size_t>(space.num_sensors())) {
    return InvalidArgumentError("rbf_width lists " + std::to_string(o.rbf_width.size()) +
                                " widths for " + std::to_string(space.num_sensors()) +
                                " sensors");
  }
  for (double w : o.rbf_width) {
    if (!(w >= 0 && std::isfinite(w))) {
      return InvalidArgumentError("rbf_width entries must be finite and >= 0");
    }
  }
  if (!(o.fading_decay > 0 && o.fading_decay <= 1)) {
    return InvalidArgumentError("fading_decay must be in (0, 1]");
  }
  if (o.fading_slots < 0 || o.fading_slots > space.memory_length()) {
    return InvalidArgumentError("fading_slots must be in [0, " +
                                std::to_string(space.memory_length()) + "]");
  }
  return Status::Ok();
}

bool EpisodeFilter::Matches(const DreamEpisode& episode) const {
  if (episode.end_time_micros < since_micros) return false;
  if (!outcomes.empty() &&
      std::find(outcomes.begin(), outcomes.end(), episode.outcome) == outcomes.end()) {
    return false;
  }
  return modes.empty() ||
         std::find(modes.begin(), modes.end(), episode.mode) != modes.end();
}

StatusOr<DreamResult> Dream(const StateSpace& space, const RewardModel& reward,
                            const TdParams& params, const QTable& start,
                            std::span<const DreamEpisode> episodes,
                            const DreamOptions& options) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point began = Clock::now();
  auto seconds_since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  AIBO_RETURN_IF_ERROR(CheckOptions(space, params, start, options));
  const int threads =
      options.threads > 0
          ? options.threads
          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  auto cancelled = [] { return CancelledError("the dream was cancelled"); };

  std::vector<const DreamEpisode*> chosen;
  for (const DreamEpisode& e : episodes) {
    if (options.filter.Matches(e)) chosen.push_back(&e);
  }
  DreamResult result{start};
  result.episodes = chosen.size();
  if (chosen.empty()) {
    result.converged = true;
    result.seconds = seconds_since(began);
    return result;
  }

  detail::Work w;
  w.n = start.num_actions();
  detail::Encoder enc(space, reward, &w);
  std::vector<bool> seen_actions(w.n, false);
  AIBO_RETURN_IF_ERROR(detail::Flatten(chosen, reward, &enc, &w, &seen_actions));
  const bool generalize =
      options.rbf || (options.fading_memory && options.fading_slots > 0);
  if (generalize) detail::BuildGeneralization(options, seen_actions, &enc, &w);
  if (Cancelled(options)) return cancelled();
  detail::Model model;
  if (options.model_replay) model = detail::BuildModel(w);
  result.transitions = w.transitions.size();

  const int n = w.n;
  const size_t states = w.keys.size();
  std::vector<float> v(states * n);
  for (size_t s = 0; s < states; ++s) {
    const float* row = start.Find(w.keys[s]);
    if (row != nullptr) {
      std::copy_n(row, n, &v[s * n]);
    } else {
      std::fill_n(&v[s * n], n, start.initial_value());
    }
  }

  const size_t num_episodes = chosen.size();
  detail::BatchPasses passes(w, params, generalize, threads);
  const Clock::time_point passes_began = Clock::now();

  for (int pass = 0; pass < options.max_passes; ++pass) {
    if (!passes.Run(options, &v, &result.max_change)) return cancelled();
    result.passes = pass + 1;
    result.updates += w.transitions.size();
    result.converged = result.max_change < options.tolerance;
    if (options.progress) {
      DreamProgress progress;
      progress.pass = result.passes;
      progress.episodes_done = num_episodes * result.passes;
      progress.updates = result.updates;
      progress.max_change = result.max_change;
      progress.eta_seconds = result.converged
                                 ? 0.0
                                 : seconds_since(passes_began) / result.passes *
                                       (options.max_passes - result.passes);
      options.progress(progress);
    }
    if (result.converged) break;
  }
  if (Cancelled(options)) return cancelled();

  if (options.model_replay && options.planning_updates > 0) {
    result.planning_updates = detail::Sweep(model, params, options, n, &v);
    if (Cancelled(options)) return cancelled();
  }

  // Rows of states outside the dream stay as they were; a state new to the table
  // is added only when the dream moved one of its values off the initial one.
  for (size_t s = 0; s < states; ++s) {
    const float* row = &v[s * n];
    if (float* old = result.table.FindMutable(w.keys[s])) {
      std::copy_n(row, n, old);
      continue;
    }
    const bool initial =
        std::all_of(row, row + n, [&](float q) { return q == start.initial_value(); });
    if (initial) continue;
    float* added = result.table.FindOrInsert(w.keys[s]);
    if (added == nullptr) return result.table.status();
    std::copy_n(row, n, added);
  }
  result.states = states;
  result.seconds = seconds_since(began);
  return result;
}

StatusOr<DreamResult> Dream(const DreamInputs& inputs,
                            std::span<const DreamEpisode> episodes,
                            const DreamOptions& options) {
  return Dream(inputs.space, inputs.reward, inputs.params, inputs.table, episodes,
               options);
}

}  // namespace aibo::learning
