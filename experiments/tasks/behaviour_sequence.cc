#include "experiments/tasks/behaviour_sequence.h"

#include <algorithm>

#include "learning/policy.h"

namespace aibo::tasks {
namespace {

using learning::ActionId;
using A = learning::ActionId;

double BallAt(const SequenceEpisode& e, size_t step) {
  return static_cast<int>(step) >= e.ball_from ? 1.0 : 0.0;
}

Status Check(const Status& s, const char* what) {
  return s.ok() ? s : InternalError(std::string(what) + ": " + s.ToString());
}

Status Teach(learning::Learner& l, const SequenceEpisode& e, EpisodeReport* report) {
  double frame[1] = {BallAt(e, 0)};
  AIBO_RETURN_IF_ERROR(Check(l.Observe(frame).status(), "observe"));
  for (size_t i = 0; i < e.wanted.size(); ++i) {
    AIBO_RETURN_IF_ERROR(Check(l.Command(e.wanted[i]), "command"));
    report->performed.push_back(e.wanted[i]);
    frame[0] = BallAt(e, i + 1);
    auto r = l.Observe(frame);
    AIBO_RETURN_IF_ERROR(Check(r.status(), "observe"));
    if (r->episode_ended) {
      report->success = r->outcome == learning::Outcome::kSuccess;
      return Status::Ok();
    }
  }
  report->success = true;
  return Check(l.Praise().status(), "praise");
}

Status Autonomous(learning::Learner& l, const SequenceEpisode& e, EpisodeReport* report) {
  double frame[1] = {BallAt(e, 0)};
  AIBO_RETURN_IF_ERROR(Check(l.Observe(frame).status(), "observe"));
  for (size_t i = 0; i < e.wanted.size(); ++i) {
    auto c = l.Choose();
    AIBO_RETURN_IF_ERROR(Check(c.status(), "choose"));
    report->performed.push_back(c->action);
    frame[0] = BallAt(e, i + 1);
    auto r = l.Observe(frame);
    AIBO_RETURN_IF_ERROR(Check(r.status(), "observe"));
    const bool right = c->action == e.wanted[i];
    if (r->episode_ended) {
      report->success = right && r->outcome == learning::Outcome::kSuccess;
      return Status::Ok();
    }
    if (!right) {
      report->success = false;
      return Check(l.Scold().status(), "scold");
    }
  }
  report->success = true;
  return Check(l.Praise().status(), "praise");
}

// Reads the greedy policy along the pattern without acting.
bool GreedyPerforms(learning::Learner& l, const SequenceEpisode& e,
                    std::vector<ActionId>* would_do) {
  std::vector<ActionId> memory;  // newest first
  const int remembered = l.state_space().memory_length();
  bool ok = true;
  for (size_t i = 0; i < e.wanted.size(); ++i) {
    const double frame[1] = {BallAt(e, i)};
    const int keep = std::min<int>(remembered, static_cast<int>(memory.size()));
    auto q = l.QValues(frame, std::span<const ActionId>(memory.data(), keep));
    if (!q.ok()) return false;
    const int want = l.actions().IndexOf(e.wanted[i]);
    would_do->push_back(l.actions().at(learning::ArgMax(*q)));
    for (int a = 0; a < static_cast<int>(q->size()); ++a) {
      if (a != want && (*q)[a] >= (*q)[want]) ok = false;  // must be the one best action
    }
    memory.insert(memory.begin(), e.wanted[i]);
  }
  return ok;
}

}  // namespace

std::vector<SequenceEpisode> BehaviourSequenceEpisodes() {
  const std::vector<ActionId> no_ball = {A::kStandUp, A::kSearchPinkBall, A::kTurnLeft,
                                         A::kTurnLeft, A::kTurnLeft};
  const std::vector<ActionId> ball = {A::kWalkBackward, A::kTurnRight, A::kWalkBackward,
                                      A::kTurnRight, A::kSingHappySong};
  std::vector<ActionId> mixed = {A::kStandUp, A::kSearchPinkBall};
  mixed.insert(mixed.end(), ball.begin(), ball.end());
  return {
      {"no ball", 1 << 30, no_ball}, {"ball seen", 0, ball}, {"ball appears", 2, mixed}};
}

bool ProtocolResult::all_patterns() const {
  return !greedy_ok.empty() &&
         std::all_of(greedy_ok.begin(), greedy_ok.end(), [](bool b) { return b; });
}

StatusOr<ProtocolResult> RunBehaviourSequence(learning::Learner& learner,
                                              const ProtocolOptions& options) {
  if (learner.state_space().num_sensors() != 1) {
    return InvalidArgumentError(
        "the behaviour-sequence task needs a learner with one sensor");
  }
  static const std::vector<SequenceEpisode> kEpisodes = BehaviourSequenceEpisodes();
  ProtocolResult result;
  for (int i = 0; i < options.taught + options.autonomous; ++i) {
    const bool teach = i < options.taught;
    const SequenceEpisode& e =
        kEpisodes[(teach ? i : i - options.taught) % kEpisodes.size()];
    EpisodeReport report{teach ? Phase::kTeach : Phase::kAutonomous, &e, {}, false};
    AIBO_RETURN_IF_ERROR(teach ? Teach(learner, e, &report)
                               : Autonomous(learner, e, &report));
    if (!teach) result.autonomous_successes += report.success;
    if (options.reporter) options.reporter(report);
  }
  for (const SequenceEpisode& e : kEpisodes) {
    std::vector<ActionId> would_do;
    result.greedy_ok.push_back(GreedyPerforms(learner, e, &would_do));
    result.greedy_actions.push_back(std::move(would_do));
  }
  return result;
}

}  // namespace aibo::tasks
