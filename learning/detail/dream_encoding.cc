#include "learning/detail/dream_encoding.h"

#include <bit>
#include <string>

namespace aibo::learning::detail {

// RewardModel::Rewards scans the final entries, so the states entries reward
// reaching are collected once.
Encoder::Encoder(const StateSpace& space, const RewardModel& reward, Work* work)
    : space_(space), work_(work), bins_(space.num_sensors()) {
  bool inserted;
  for (const RewardEntry& e : reward.List()) rewarded_.Insert(e.key.state, &inserted);
}

StatusOr<uint32_t> Encoder::Visit(std::span<const double> raw,
                                  const ShortTermMemory& memory) {
  AIBO_RETURN_IF_ERROR(space_.Discretize(raw, bins_));
  const StateKey key = space_.Key(bins_, memory);
  bool inserted;
  const uint32_t dense = index_.Insert(key, &inserted);
  if (inserted) {
    work_->keys.push_back(key);
    work_->bins.insert(work_->bins.end(), bins_.begin(), bins_.end());
    work_->memories.push_back(memory);
    work_->rewarded.push_back(rewarded_.Contains(key));
  }
  return dense;
}

uint32_t Encoder::Intern(std::span<const int> bins, const ShortTermMemory& memory) {
  const StateKey key = space_.Key(bins, memory);
  bool inserted;
  const uint32_t dense = index_.Insert(key, &inserted);
  if (inserted) work_->keys.push_back(key);
  return dense;
}

Status Flatten(std::span<const DreamEpisode* const> episodes, const RewardModel& reward,
               Encoder* enc, Work* w, std::vector<bool>* seen_actions) {
  const ActionSet& actions = enc->space().actions();
  const int memory_length = enc->space().memory_length();
  std::vector<uint32_t> local_of;  // dense -> local, valid when stamp matches
  std::vector<uint32_t> stamp;
  auto local = [&](uint32_t dense, uint32_t episode) {
    if (dense >= local_of.size()) {
      local_of.resize(dense + 1);
      stamp.resize(dense + 1, ~uint32_t{0});
    }
    if (stamp[dense] != episode) {
      stamp[dense] = episode;
      local_of[dense] =
          static_cast<uint32_t>(w->local_state.size() - w->local_begin.back());
      w->local_state.push_back(dense);
    }
    return local_of[dense];
  };
  std::vector<uint64_t> touched;  // per local state, a bit per action taken there
  w->episode_begin.push_back(0);
  w->local_begin.push_back(0);
  w->slot_begin.push_back(0);
  for (size_t e = 0; e < episodes.size(); ++e) {
    const DreamEpisode& ep = *episodes[e];
    const uint32_t id = static_cast<uint32_t>(e);
    auto context = [&](size_t step) {
      return "episode " + std::to_string(e) +
             (step == 0 ? std::string(" start frame")
                        : " step " + std::to_string(step - 1));
    };
    ShortTermMemory memory(memory_length);
    StatusOr<uint32_t> first = enc->Visit(ep.start_raw, memory);
    if (!first.ok()) return first.status().WithContext(context(0));
    uint32_t from = local(*first, id);
    StateKey from_key = w->keys[*first];
    for (size_t i = 0; i < ep.steps.size(); ++i) {
      const int a = actions.IndexOf(ep.steps[i].action);
      if (a < 0) {
        return InvalidArgumentError(context(i + 1) + ": action '" +
                                    std::string(ActionName(ep.steps[i].action)) +
                                    "' is not enabled in this learner");
      }
      (*seen_actions)[a] = true;
      memory.Push(a);
      StatusOr<uint32_t> next = enc->Visit(ep.steps[i].raw, memory);
      if (!next.ok()) return next.status().WithContext(context(i + 1));
      const StateKey to_key = w->keys[*next];
      // As the live learner does, only states with entries are looked up.
      Reward r = w->rewarded[*next]
                     ? reward.Lookup(TransitionKey{true, from_key, a, to_key})
                     : Reward{};
      // The stored episode ended at this step with a verdict (praise, scolding,
      // or a final entry the robot reached): its final value stands.
      const bool judged_here =
          i + 1 == ep.steps.size() &&
          (ep.outcome == Outcome::kSuccess || ep.outcome == Outcome::kFailure);
      if (r.final() && !judged_here && ep.steps[i].source == ActionSource::kPerson &&
          !reward.options().finals_judge_commands) {
        r = Reward{reward.options().remote_control_reward, RewardKind::kRemoteControl};
      }
      // A final entry ends the dreamt episode where it ends episodes live.
      const bool terminal = r.final() && (r.ends || judged_here);
      const uint32_t to = local(*next, id);
      if (i > 0 && !w->transitions.back().final) {
        w->transitions.back().next_action = static_cast<int8_t>(a);
      }
      w->transitions.push_back(Transition{from, to, static_cast<float>(r.value),
                                          static_cast<uint8_t>(a), -1, terminal});
      from = to;
      from_key = to_key;
    }
    const uint32_t locals =
        static_cast<uint32_t>(w->local_state.size()) - w->local_begin.back();
    touched.assign(locals, 0);
    for (size_t i = w->episode_begin.back(); i < w->transitions.size(); ++i) {
      touched[w->transitions[i].from] |= uint64_t{1} << w->transitions[i].action;
    }
    for (uint32_t l = 0; l < locals; ++l) {
      for (uint64_t bits = touched[l]; bits != 0; bits &= bits - 1) {
        w->slots.push_back(Slot{l, static_cast<uint32_t>(std::countr_zero(bits))});
      }
    }
    w->episode_begin.push_back(static_cast<uint32_t>(w->transitions.size()));
    w->local_begin.push_back(static_cast<uint32_t>(w->local_state.size()));
    w->slot_begin.push_back(static_cast<uint32_t>(w->slots.size()));
  }
  w->visited = w->keys.size();
  // Counting sort of the slots by pair; slots are numbered in episode order.
  const size_t entries = w->visited * w->n;
  w->entry_begin.assign(entries + 1, 0);
  std::vector<uint32_t> entry_of(w->slots.size());
  for (size_t e = 0; e + 1 < w->slot_begin.size(); ++e) {
    const uint32_t* dense = &w->local_state[w->local_begin[e]];
    for (uint32_t i = w->slot_begin[e]; i < w->slot_begin[e + 1]; ++i) {
      entry_of[i] = dense[w->slots[i].local] * w->n + w->slots[i].action;
      ++w->entry_begin[entry_of[i] + 1];
    }
  }
  for (size_t i = 0; i < entries; ++i) w->entry_begin[i + 1] += w->entry_begin[i];
  w->entry_slots.resize(w->slots.size());
  std::vector<uint32_t> fill(w->entry_begin.begin(), w->entry_begin.end() - 1);
  for (uint32_t i = 0; i < w->slots.size(); ++i) w->entry_slots[fill[entry_of[i]]++] = i;
  return Status::Ok();
}

}  // namespace aibo::learning::detail
