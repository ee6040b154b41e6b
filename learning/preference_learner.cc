#include "learning/preference_learner.h"

#include <cstring>
#include <sstream>

#include "learning/detail/bytes.h"

namespace aibo::learning {
namespace {
constexpr char kMagic[8] = {'A', 'I', 'B', 'O', 'P', 'R', 'F', '1'};
}

PreferenceLearner::PreferenceLearner(StateSpace space, const LearnerConfig& config,
                                     const LearnerOptions& options)
    : space_(std::move(space)),
      policy_(config.policy),
      params_(config.preference),
      reward_(config.reward),
      rng_(options.seed),
      clock_(options.clock),
      weights_(space_.actions().size(), 0.0f) {}

StatusOr<StepResult> PreferenceLearner::Observe(std::span<const double> raw) {
  std::vector<int> bins(space_.num_sensors());
  AIBO_RETURN_IF_ERROR(space_.Discretize(raw, bins));
  ShortTermMemory none(0);
  const StateKey key = space_.Key(bins, none);
  StepResult r;
  r.episode = episode_;
  r.time_micros = clock_ ? clock_->NowMicros() : 0;
  r.previous = has_state_ ? current_ : key;
  r.state = key;
  if (pending_) {
    pending_ = false;
    ++step_;
    r.transition = true;
    r.action = space_.actions().at(pending_action_);
    r.source = pending_source_;
    last_action_ = pending_action_;
  }
  r.step = step_;
  current_ = key;
  has_state_ = true;
  return r;
}

Status PreferenceLearner::ProposeInto(Choice* choice) {
  if (!has_state_) {
    return FailedPreconditionError(
        "episode " + std::to_string(episode_) +
        " has no observed state yet; send a sensor frame first");
  }
  if (pending_) return FailedPreconditionError("an action is still running");
  choice->probabilities.resize(weights_.size());
  ActionProbabilities(policy_, weights_, choice->probabilities);
  choice->index = SampleIndex(choice->probabilities, &rng_);
  choice->action = space_.actions().at(choice->index);
  choice->greedy = IsGreedy(weights_, choice->index);
  return Status::Ok();
}

Status PreferenceLearner::ChooseInto(Choice* choice) {
  AIBO_RETURN_IF_ERROR(ProposeInto(choice));
  return Act(choice->action, ActionSource::kPolicy);
}

Status PreferenceLearner::Act(ActionId action, ActionSource source) {
  const int index = space_.actions().IndexOf(action);
  if (index < 0) {
    return InvalidArgumentError("action '" + std::string(ActionName(action)) +
                                "' is not enabled in this learner");
  }
  if (!has_state_) {
    return FailedPreconditionError(
        "episode " + std::to_string(episode_) +
        " has no observed state yet; send a sensor frame first");
  }
  if (pending_) return FailedPreconditionError("an action is still running");
  pending_ = true;
  pending_action_ = index;
  pending_source_ = source;
  return Status::Ok();
}

StatusOr<FeedbackResult> PreferenceLearner::Feedback(bool positive) {
  if (!has_state_) {
    return FailedPreconditionError("episode " + std::to_string(episode_) +
                                   " has no observed state to judge");
  }
  FeedbackResult r;
  r.episode = episode_;
  r.state = current_;
  r.reward = positive
                 ? Reward{reward_.options().positive_reward, RewardKind::kPositiveFinal}
                 : Reward{reward_.options().negative_reward, RewardKind::kNegativeFinal};
  if (last_action_ >= 0) {
    weights_[last_action_] += static_cast<float>(positive ? params_.step : -params_.step);
    r.learnt_transition = true;
  }
  EndEpisode(positive ? Outcome::kSuccess : Outcome::kFailure);
  return r;
}

void PreferenceLearner::EndEpisode(Outcome) {
  has_state_ = false;
  pending_ = false;
  last_action_ = -1;
  ++episode_;
  step_ = 0;
}

StatusOr<std::vector<float>> PreferenceLearner::QValues(std::span<const double> raw,
                                                        std::span<const ActionId>) {
  std::vector<int> bins(space_.num_sensors());
  AIBO_RETURN_IF_ERROR(space_.Discretize(raw, bins));
  return weights_;
}

Explanation PreferenceLearner::MakeExplanation() const {
  Explanation e;
  e.state = current_;
  e.q = weights_;
  e.probabilities.resize(weights_.size());
  ActionProbabilities(policy_, weights_, e.probabilities);
  e.greedy = space_.actions().at(ArgMax(weights_));
  std::ostringstream t;
  t << "preference baseline: one weight per action, the same in every state; would "
       "choose "
    << ActionName(e.greedy) << " (weight " << weights_[ArgMax(weights_)] << ")";
  e.text = t.str();
  return e;
}

StatusOr<Explanation> PreferenceLearner::Explain() { return MakeExplanation(); }

StatusOr<Explanation> PreferenceLearner::Explain(std::span<const double> raw,
                                                 std::span<const ActionId>) {
  std::vector<int> bins(space_.num_sensors());
  AIBO_RETURN_IF_ERROR(space_.Discretize(raw, bins));
  return MakeExplanation();
}

StatusOr<Explanation> PreferenceLearner::Explain(StateKey key) {
  std::vector<int> bins(space_.num_sensors());
  ShortTermMemory m(space_.memory_length());
  AIBO_RETURN_IF_ERROR(space_.Decode(key, bins, &m));
  return MakeExplanation();
}

std::string PreferenceLearner::SaveState() const {
  std::string out;
  detail::ByteWriter w(&out);
  w.PutBytes(kMagic, sizeof kMagic);
  w.Put<uint32_t>(weights_.size());
  w.PutBytes(weights_.data(), weights_.size() * sizeof(float));
  w.Put<uint64_t>(episode_);
  w.Put<uint32_t>(step_);
  w.Put<uint8_t>(has_state_);
  w.Put<uint64_t>(current_);
  w.Put<uint8_t>(pending_);
  w.Put<int32_t>(pending_action_);
  w.Put<uint8_t>(static_cast<uint8_t>(pending_source_));
  w.Put<int32_t>(last_action_);
  uint64_t rng[4];
  rng_.GetState(rng);
  for (uint64_t v : rng) w.Put<uint64_t>(v);
  return out;
}

Status PreferenceLearner::LoadState(std::string_view bytes) {
  detail::ByteReader r(bytes);
  char magic[sizeof kMagic];
  if (!r.GetBytes(magic, sizeof magic) || std::memcmp(magic, kMagic, sizeof magic) != 0) {
    return InvalidArgumentError("bytes are not a saved preference learner state");
  }
  uint32_t n = 0;
  if (!r.Get(&n)) return DataLossError("preference state is truncated");
  if (n != weights_.size()) {
    return InvalidArgumentError("saved state has " + std::to_string(n) +
                                " actions; this learner has " +
                                std::to_string(weights_.size()));
  }
  std::vector<float> weights(n);
  uint64_t episode, current;
  uint32_t step;
  uint8_t has_state, pending, source;
  int32_t pending_action, last_action;
  uint64_t rng[4];
  if (!r.GetBytes(weights.data(), n * sizeof(float)) || !r.Get(&episode) ||
      !r.Get(&step) || !r.Get(&has_state) || !r.Get(&current) || !r.Get(&pending) ||
      !r.Get(&pending_action) || !r.Get(&source) || !r.Get(&last_action) ||
      !r.Get(&rng[0]) || !r.Get(&rng[1]) || !r.Get(&rng[2]) || !r.Get(&rng[3])) {
    return DataLossError("preference state is truncated");
  }
  if (pending_action < 0 || pending_action >= static_cast<int32_t>(n) ||
      last_action < -1 || last_action >= static_cast<int32_t>(n) || source > 2 ||
      r.remaining() != 0) {
    return DataLossError("preference state holds values out of range");
  }
  weights_ = std::move(weights);
  episode_ = episode;
  step_ = step;
  has_state_ = has_state != 0;
  current_ = current;
  pending_ = pending != 0;
  pending_action_ = pending_action;
  pending_source_ = static_cast<ActionSource>(source);
  last_action_ = last_action;
  rng_.SetState(rng);
  return Status::Ok();
}

uint64_t PreferenceLearner::Fingerprint() const {
  uint64_t h = 0xCBF29CE484222325ull;
  for (float w : weights_) {
    uint32_t bits;
    std::memcpy(&bits, &w, sizeof bits);
    h = (h ^ bits) * 0x100000001B3ull;
  }
  return h;
}

}  // namespace aibo::learning
