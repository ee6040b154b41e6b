#include "clients/teacher/judge.h"

#include <algorithm>

#include "learning/actions.h"

namespace aibo::teacher {

Judge::Judge(const Behaviour* behaviour) : behaviour_(behaviour) {}

void Judge::StartEpisode() {
  active_ = -1;
  pos_ = held_ = steps_ = out_of_yard_ = 0;
  released_ = said_ = false;
}

void Judge::Begin(int rule) {
  active_ = rule;
  pos_ = held_ = 0;
  released_ = said_ = false;
}

std::string Judge::rule() const {
  return active_ >= 0 ? behaviour_->rules[active_].name : std::string();
}

void Judge::Select(const Senses& senses) {
  const auto& rules = behaviour_->rules;
  for (int i = 0; i < static_cast<int>(rules.size()); ++i) {
    // A latched rule runs on; only rules listed before it may take over.
    if (i == active_ && rules[i].latch) return;
    if (rules[i].when.Holds(senses)) {
      if (i != active_) Begin(i);
      return;
    }
  }
  active_ = -1;
}

int Judge::Expected(const Senses& senses) {
  if (active_ < 0) return -1;
  const Rule& r = behaviour_->rules[active_];
  int p = pos_;
  const int n_seq = static_cast<int>(r.sequence.size());
  if (p < n_seq) return r.sequence[p];
  p -= n_seq;
  if (!r.loop.empty()) {
    const int n_loop = static_cast<int>(r.loop.size());
    if (r.loops == 0 || p < r.loops * n_loop) return r.loop[p % n_loop];
    p -= r.loops * n_loop;
  }
  if (r.hold >= 0 && !released_) {
    if (!r.until->Holds(senses)) return r.hold;
    released_ = true;
  }
  if (p < static_cast<int>(r.then.size())) return r.then[p];
  return -1;
}

bool Judge::Complete() const {
  if (active_ < 0) return false;
  const Rule& r = behaviour_->rules[active_];
  if (!r.finite()) return false;
  const int total =
      static_cast<int>(r.sequence.size() + r.loop.size() * r.loops + r.then.size());
  return pos_ >= total && (r.hold < 0 || released_);
}

int Judge::Wanted(const Senses& now) {
  Select(now);
  return Expected(now);
}

Verdict Judge::Step(const Senses& before, int action, const Senses& after,
                    const WorldFacts& facts, bool tolerated) {
  using K = Verdict::Kind;
  Select(before);
  const int wanted = Expected(before);
  ++steps_;
  const Behaviour& b = *behaviour_;
  if (b.fail_on_wall && facts.wall_hit) {
    return {K::kFailure, "walked into a wall (" + learning::ActionNameForId(action) + ")"};
  }
  out_of_yard_ = facts.in_yard ? 0 : out_of_yard_ + 1;
  if (b.left_yard_steps > 0 && out_of_yard_ > b.left_yard_steps) {
    return {K::kFailure,
            "out of the yard for " + std::to_string(out_of_yard_) + " actions"};
  }
  if (active_ >= 0) {
    const Rule& r = b.rules[active_];
    if (wanted >= 0 && action == wanted) {
      if (r.hold >= 0 && action == r.hold && !released_ &&
          pos_ >= static_cast<int>(r.sequence.size() + r.loop.size() * r.loops)) {
        ++held_;
      } else {
        ++pos_;
      }
    } else if (!tolerated) {
      if (r.strict && wanted >= 0) {
        return {K::kFailure, learning::ActionNameForId(action) + " where '" + r.name + "' wants " +
                                 learning::ActionNameForId(wanted)};
      }
      if (std::find(r.forbid.begin(), r.forbid.end(), action) != r.forbid.end()) {
        return {K::kFailure, learning::ActionNameForId(action) + " is wrong while '" + r.name + "'"};
      }
    }
  }
  for (const Condition& c : b.fail_when) {
    if (c.Holds(after))
      return {K::kFailure, "'" + c.text() + "' after " + learning::ActionNameForId(action)};
  }
  if (b.success && b.success->Holds(after)) {
    return {K::kSuccess, "'" + b.success->text() + "' after " + learning::ActionNameForId(action)};
  }
  if (b.success_on_pattern && Complete()) {
    return {K::kSuccess, "completed '" + b.rules[active_].name + "'"};
  }
  if (Complete()) Begin(active_);  // a finished pattern that is no success starts over
  if (steps_ >= b.max_steps) {
    return {K::kFailure, "not done after " + std::to_string(steps_) + " actions"};
  }
  return {K::kContinue, ""};
}

int Judge::TakeSay() {
  if (active_ < 0 || said_) return -1;
  const Rule& r = behaviour_->rules[active_];
  if (r.say < 0 || released_) return -1;
  const int before_hold = static_cast<int>(r.sequence.size() + r.loop.size() * r.loops);
  if (pos_ < before_hold || held_ < r.say_after) return -1;
  said_ = true;
  return r.say;
}

}  // namespace aibo::teacher
