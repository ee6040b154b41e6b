#include "learning/ambiguity.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace aibo::learning {

namespace {

bool SameFinalKey(const TransitionKey& a, const TransitionKey& b, bool transition) {
  if (a.state != b.state) return false;
  if (!transition) return true;
  return a.has_previous == b.has_previous && a.previous == b.previous &&
         a.action == b.action;
}

std::string Actions(const std::vector<ActionId>& actions) {
  if (actions.empty()) return "(no action)";
  std::string out;
  for (ActionId a : actions) {
    if (!out.empty()) out += ", ";
    out += ActionName(a);
  }
  return out;
}

std::string Number(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

// A sensor's range for the margin: its discretizer's, when it has one.
double Scale(const SensorSpec& spec) {
  const Discretizer& d = spec.discretizer;
  return d.continuous() ? d.max() - d.min() : 0.0;
}

// A few lines for a person: the entry and its state, the two histories, the
// sensor that differed and where an edge would separate them.
std::string Describe(const AmbiguityReport& r, const StateSpace& space) {
  std::ostringstream o;
  const RewardEntry& e = r.entry;
  o << "reward entry " << e.id << " (" << RewardKindName(e.kind) << "), state "
    << e.key.state;
  if (r.decoded) {
    o << " [";
    for (int i = 0; i < space.num_sensors(); ++i) {
      o << (i ? ", " : "") << space.sensor(i).name << " bin " << r.bins[i] << " ("
        << space.sensor(i).discretizer.Describe() << ")";
    }
    o << "; memory " << (r.memory.empty() ? "empty" : Actions(r.memory)) << "]";
  }
  if (e.keyed_on_transition) {
    o << ", reached from state " << e.key.previous;
    if (e.key.action >= 0) o << " by " << ActionName(space.actions().at(e.key.action));
  }
  o << ", was praised " << r.praised << (r.praised == 1 ? " time" : " times")
    << " and scolded " << r.scolded << (r.scolded == 1 ? " time" : " times") << ".\n";
  o << "  praised after: " << Actions(r.praised_history.actions) << " (episode "
    << r.praised_history.episode << ")\n";
  o << "  scolded after: " << Actions(r.scolded_history.actions) << " (episode "
    << r.scolded_history.episode << ")\n";
  if (r.best < 0) {
    o << "  No sensor separates them: the difference is in something the sensors do "
         "not see, or the judgements were inconsistent.\n";
    return o.str();
  }
  const SensorSeparation& s = r.sensors[r.best];
  const bool below = s.order == SensorSeparation::Order::kPraisedBelow;
  o << "  " << s.name << (s.previous_frame ? " (the frame before)" : "")
    << " separates them: praised at " << Number(s.praised_min) << ".."
    << Number(s.praised_max) << ", scolded at " << Number(s.scolded_min) << ".."
    << Number(s.scolded_max) << " (praised " << (below ? "below" : "above")
    << "); a bin edge at " << Number(s.edge) << " would tell them apart.\n";
  return o.str();
}

}  // namespace

void Separate(double scale, SensorSeparation* s) {
  double gap = 0;
  if (s->praised_max < s->scolded_min) {
    s->order = SensorSeparation::Order::kPraisedBelow;
    s->edge = (s->praised_max + s->scolded_min) / 2;
    gap = s->scolded_min - s->praised_max;
  } else if (s->praised_min > s->scolded_max) {
    s->order = SensorSeparation::Order::kPraisedAbove;
    s->edge = (s->scolded_max + s->praised_min) / 2;
    gap = s->praised_min - s->scolded_max;
  } else {
    s->order = SensorSeparation::Order::kNone;
    s->edge = 0;
    s->margin = 0;
    return;
  }
  if (scale <= 0) {
    scale = std::max(s->praised_max, s->scolded_max) -
            std::min(s->praised_min, s->scolded_min);
  }
  s->margin = gap / scale;
}

AmbiguityFinder::AmbiguityFinder(const RewardOptions& options, int num_sensors)
    : keyer_(options), num_sensors_(num_sensors) {}

Status AmbiguityFinder::Check(const std::vector<double>& values, uint64_t episode,
                              const char* which) const {
  if (static_cast<int>(values.size()) != num_sensors_) {
    return InvalidArgumentError("episode " + std::to_string(episode) + ": the " + which +
                                " holds " + std::to_string(values.size()) +
                                " sensor values, the state space has " +
                                std::to_string(num_sensors_));
  }
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      return InvalidArgumentError("episode " + std::to_string(episode) + ": the " +
                                  which + "'s value " + std::to_string(i) +
                                  " is not finite");
    }
  }
  return Status::Ok();
}

Status AmbiguityFinder::Add(const JudgedStep& step) {
  AIBO_RETURN_IF_ERROR(Check(step.raw, step.episode, "judged frame"));
  if (!step.previous_raw.empty()) {
    AIBO_RETURN_IF_ERROR(Check(step.previous_raw, step.episode, "frame before"));
  }
  ++judgements_;
  const uint64_t hash = keyer_.FinalKeyHash(step.key);
  auto it = tracked_.find(hash);
  if (it == tracked_.end()) {
    if (tracked_.size() >= kMaxKeys) {
      ++untracked_;
      return Status::Ok();
    }
    it = tracked_.emplace(hash, Tracked{step.key, {}, {}}).first;
  }
  Side& side = step.positive ? it->second.praised : it->second.scolded;
  const auto widen = [this](std::vector<Range>* ranges, const std::vector<double>& v) {
    ranges->resize(num_sensors_);
    for (int i = 0; i < num_sensors_; ++i) {
      (*ranges)[i].min = std::min((*ranges)[i].min, v[i]);
      (*ranges)[i].max = std::max((*ranges)[i].max, v[i]);
    }
  };
  ++side.count;
  widen(&side.raw, step.raw);
  if (!step.previous_raw.empty()) {
    ++side.with_previous;
    widen(&side.previous, step.previous_raw);
  }
  const size_t skip =
      step.history.size() > kMaxHistory ? step.history.size() - kMaxHistory : 0;
  side.example.episode = step.episode;
  side.example.actions.assign(step.history.begin() + static_cast<std::ptrdiff_t>(skip),
                              step.history.end());
  return Status::Ok();
}

void AmbiguityFinder::Forget(const TransitionKey& key) {
  tracked_.erase(keyer_.FinalKeyHash(key));
}

std::vector<AmbiguityReport> AmbiguityFinder::Reports(const StateSpace& space,
                                                      const RewardModel& model) const {
  std::vector<AmbiguityReport> out;
  for (const RewardEntry& e : model.List()) {
    if (e.kind != RewardKind::kPositiveFinal && e.kind != RewardKind::kNegativeFinal)
      continue;
    const auto it = tracked_.find(keyer_.FinalKeyHash(e.key));
    if (it == tracked_.end()) continue;
    const Tracked& t = it->second;
    if (!SameFinalKey(t.key, e.key, e.keyed_on_transition)) continue;
    if (t.praised.count == 0 || t.scolded.count == 0) continue;

    AmbiguityReport r;
    r.entry = e;
    r.praised = t.praised.count;
    r.scolded = t.scolded.count;
    r.praised_history = t.praised.example;
    r.scolded_history = t.scolded.example;
    std::vector<int> bins(space.num_sensors());
    ShortTermMemory memory(space.memory_length());
    if (space.Decode(e.key.state, bins, &memory).ok()) {
      r.decoded = true;
      r.bins = std::move(bins);
      for (int age = 0; age < memory.length(); ++age) {
        if (memory.at(age) >= 0) r.memory.push_back(space.actions().at(memory.at(age)));
      }
    }
    const auto add = [&](const std::vector<Range>& praised,
                         const std::vector<Range>& scolded, bool previous) {
      for (int i = 0; i < space.num_sensors(); ++i) {
        SensorSeparation s;
        s.sensor = i;
        s.name = space.sensor(i).name;
        s.previous_frame = previous;
        s.praised_min = praised[i].min;
        s.praised_max = praised[i].max;
        s.scolded_min = scolded[i].min;
        s.scolded_max = scolded[i].max;
        Separate(Scale(space.sensor(i)), &s);
        r.sensors.push_back(std::move(s));
      }
    };
    add(t.praised.raw, t.scolded.raw, false);
    if (t.praised.with_previous == t.praised.count &&
        t.scolded.with_previous == t.scolded.count) {
      add(t.praised.previous, t.scolded.previous, true);
    }
    for (int i = 0; i < static_cast<int>(r.sensors.size()); ++i) {
      if (r.sensors[i].separates() &&
          (r.best < 0 || r.sensors[i].margin > r.sensors[r.best].margin)) {
        r.best = i;
      }
    }
    r.text = Describe(r, space);
    out.push_back(std::move(r));
  }
  std::sort(out.begin(), out.end(),
            [](const AmbiguityReport& a, const AmbiguityReport& b) {
              return a.entry.id < b.entry.id;
            });
  return out;
}

}  // namespace aibo::learning
