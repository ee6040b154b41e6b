#include "learning/dreamer.h"

#include <gtest/gtest.h>

#include <atomic>

#include "learning/rng.h"
#include "learning/td_learner.h"
#include "learning/thesis_settings.h"

namespace aibo::learning {
namespace {

constexpr ActionId kA = ActionId::kWalkForward;
constexpr ActionId kB = ActionId::kTurnLeft;
constexpr ActionId kC = ActionId::kLookUp;
constexpr ActionId kD = ActionId::kSitDown;
constexpr ActionId kX = ActionId::kTurnRight;
const std::vector<double> kNoBall = {0};
const std::vector<double> kBall = {1};

// Drives a real learner through episodes and records them as the daemon would
// hand them to the Dreamer.
class Recorder {
 public:
  explicit Recorder(LearnerConfig config) : config_(std::move(config)) {
    auto l = MakeLearner(config_, {.seed = 7});
    EXPECT_TRUE(l.ok()) << l.status().ToString();
    learner_ = std::move(l).value();
    td_ = dynamic_cast<TdLearner*>(learner_.get());
  }

  void Start(const std::vector<double>& raw) {
    episode_ = DreamEpisode{};
    episode_.start_raw = raw;
    ended_ = false;
    ASSERT_TRUE(td_->Observe(raw).ok());
  }
  void Step(ActionId action, const std::vector<double>& raw) {
    ASSERT_FALSE(ended_);
    ASSERT_TRUE(td_->Act(action, ActionSource::kPolicy).ok());
    auto r = td_->Observe(raw);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    episode_.steps.push_back(DreamStep{raw, action});
    ended_ = r->episode_ended;
  }
  // Praise (success), scolding (failure) or an abort; a final state already
  // reached ends the episode by itself.
  void End(Outcome outcome, int64_t time = 0, std::string mode = "teach") {
    if (!ended_) {
      if (outcome == Outcome::kSuccess) {
        ASSERT_TRUE(td_->Praise().ok());
      } else if (outcome == Outcome::kFailure) {
        ASSERT_TRUE(td_->Scold().ok());
      } else {
        td_->EndEpisode(outcome);
      }
    }
    episode_.outcome = outcome;
    episode_.end_time_micros = time;
    episode_.mode = std::move(mode);
    episodes_.push_back(episode_);
  }
  // One episode of the behaviour-sequence tests: from no ball, every action but
  // the last leaves the ball unseen and the last one finds it.
  void Sequence(const std::vector<ActionId>& actions, Outcome outcome, int64_t time = 0,
                std::string mode = "teach") {
    Start(kNoBall);
    for (size_t i = 0; i < actions.size(); ++i)
      Step(actions[i], i + 1 == actions.size() ? kBall : kNoBall);
    End(outcome, time, std::move(mode));
  }

  StatusOr<DreamResult> Dream(const DreamOptions& options,
                              const TdParams* params = nullptr,
                              const QTable* start = nullptr) const {
    return learning::Dream(
        td_->state_space(), td_->reward_model(), params != nullptr ? *params : config_.td,
        start != nullptr ? *start : *td_->q_table(), episodes_, options);
  }

  // Q(s, action) in `table` for raw values and memory (newest first).
  float Q(const QTable& table, const std::vector<double>& raw,
          std::vector<ActionId> memory, ActionId action) const {
    StateSpace space = td_->state_space();
    ShortTermMemory m(space.memory_length());
    for (size_t i = memory.size(); i-- > 0;) m.Push(space.actions().IndexOf(memory[i]));
    auto key = space.Encode(raw, m);
    EXPECT_TRUE(key.ok());
    const float* row = table.Find(*key);
    return row == nullptr ? table.initial_value() : row[space.actions().IndexOf(action)];
  }
  // The action the learner would choose greedily with `table` installed.
  ActionId Greedy(const QTable& table, const std::vector<double>& raw,
                  std::vector<ActionId> memory) {
    auto copy = MakeLearner(config_, {.seed = 7});
    auto* td = dynamic_cast<TdLearner*>(copy->get());
    EXPECT_TRUE(td->ReplaceTable(table).ok());
    auto e = td->Explain(raw, memory);
    EXPECT_TRUE(e.ok());
    return e->greedy;
  }

  StateKey Key(const std::vector<double>& raw) const {
    StateSpace space = td_->state_space();
    auto key = space.Encode(raw, ShortTermMemory(space.memory_length()));
    EXPECT_TRUE(key.ok());
    return *key;
  }
  TdLearner& learner() { return *td_; }
  std::vector<DreamEpisode>& episodes() { return episodes_; }
  const LearnerConfig& config() const { return config_; }

 private:
  LearnerConfig config_;
  std::unique_ptr<Learner> learner_;
  TdLearner* td_ = nullptr;
  DreamEpisode episode_;
  bool ended_ = false;
  std::vector<DreamEpisode> episodes_;
};

// LearningTestConfig raw values: every continuous sensor in bin 0, ball seen.
std::vector<double> LearningFrame(double distance = 200, double ball = 1) {
  return {distance, 100, -15, -20, ball, -60, -70};
}

// Options for a dream that runs to convergence (a tolerance of 1e-7) within
// max_passes.
DreamOptions Converging(int max_passes) {
  DreamOptions o;
  o.max_passes = max_passes;
  o.tolerance = 1e-7;
  return o;
}

// Random episodes over the learning test's sensors, ending in praise, scolding
// or an abort.
void RecordRandom(Recorder* r, int episodes, uint64_t seed) {
  Rng rng(seed);
  const ActionSet& actions = r->learner().actions();
  auto frame = [&] {
    return std::vector<double>{100 + 800 * rng.Uniform(),       33 + 1061 * rng.Uniform(),
                               -20 + 41 * rng.Uniform(),        -26 + 52 * rng.Uniform(),
                               rng.Uniform() < 0.5 ? 0.0 : 1.0, -90 + 180 * rng.Uniform(),
                               -82 + 125 * rng.Uniform()};
  };
  for (int e = 0; e < episodes; ++e) {
    r->Start(frame());
    const int steps = 1 + static_cast<int>(rng.Uniform() * 6);
    for (int i = 0; i < steps; ++i) {
      r->Step(actions.at(static_cast<int>(rng.Uniform() * actions.size())), frame());
      if (!r->learner().has_state()) break;
    }
    const double u = rng.Uniform();
    r->End(u < 0.3   ? Outcome::kSuccess
           : u < 0.5 ? Outcome::kFailure
                     : Outcome::kAborted,
           e);
  }
}

TEST(DreamerTest, ReplayConvergesToTheDiscountedReturnOfTheRecordedChain) {
  Recorder r(BehaviourSequenceConfig());
  r.Sequence({kA, kB, kC, kD}, Outcome::kSuccess);
  auto d = r.Dream(Converging(500));
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_TRUE(d->converged);
  EXPECT_EQ(d->episodes, 1u);
  EXPECT_EQ(d->transitions, 4u);
  EXPECT_EQ(d->updates, 4u * d->passes);
  const double g = r.config().td.gamma;
  EXPECT_NEAR(r.Q(d->table, kNoBall, {}, kA), g * g * g, 1e-4);
  EXPECT_NEAR(r.Q(d->table, kNoBall, {kC, kB, kA}, kD), 1.0, 1e-4);
}

TEST(DreamerTest, RewardsLearntLaterReachEarlierEpisodes) {
  Recorder r(BehaviourSequenceConfig());
  // The first time the robot sits after walking nobody says anything...
  r.Sequence({kA, kD}, Outcome::kAborted);
  const float before = r.Q(*r.learner().q_table(), kNoBall, {}, kA);
  EXPECT_EQ(before, 0.0f);
  // ...and later the same sequence is praised.
  r.Sequence({kA, kD}, Outcome::kSuccess);
  auto d = r.Dream(Converging(300));
  ASSERT_TRUE(d.ok());
  EXPECT_NEAR(r.Q(d->table, kNoBall, {}, kA), r.config().td.gamma, 1e-3);
}

TEST(DreamerTest, RbfGeneralizesToNeighbouringBinsOfContinuousSensorsOnly) {
  Recorder r(LearningTestConfig());
  r.Start(LearningFrame());
  r.Step(kA, LearningFrame());
  r.End(Outcome::kSuccess);
  const std::vector<double> near = LearningFrame(500);  // Distance bin 1 instead of 0
  const std::vector<double> no_ball = LearningFrame(200, 0);
  ASSERT_EQ(r.Q(*r.learner().q_table(), near, {}, kA), 0.0f);

  DreamOptions o;
  o.max_passes = 100;
  auto plain = r.Dream(o);
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(r.Greedy(plain->table, LearningFrame(), {}), kA);
  EXPECT_NE(r.Greedy(plain->table, near, {}), kA);

  o.rbf = true;
  auto rbf = r.Dream(o);
  ASSERT_TRUE(rbf.ok());
  EXPECT_EQ(r.Greedy(rbf->table, near, {}), kA);
  EXPECT_GT(r.Q(rbf->table, near, {}, kA), 0.5f);
  // Pink_Ball is an integer sensor: never blended.
  EXPECT_EQ(r.Q(rbf->table, no_ball, {}, kA), 0.0f);
  EXPECT_NE(r.Greedy(rbf->table, no_ball, {}), kA);

  // A width of 0 on Distance turns its blending off.
  o.rbf_width = {0, 1, 1, 1, 1, 1, 1};
  auto narrow = r.Dream(o);
  ASSERT_TRUE(narrow.ok());
  EXPECT_NE(r.Greedy(narrow->table, near, {}), kA);
}

TEST(DreamerTest, AnUnvisitedNeighbourTakesItsSourcesValueNotTheirChange) {
  Recorder r(LearningTestConfig());
  r.Start(LearningFrame());
  r.Step(kA, LearningFrame());
  r.End(Outcome::kSuccess);
  // Online learning had over-estimated the step (2 where the praise gives 1),
  // and the neighbouring Distance bin had never been tried.
  QTable start = *r.learner().q_table();
  start.FindOrInsert(r.Key(LearningFrame()))[r.learner().actions().IndexOf(kA)] = 2.0f;
  const std::vector<double> near = LearningFrame(500);
  ASSERT_EQ(r.Q(start, near, {}, kA), 0.0f);
  DreamOptions o = Converging(300);
  o.rbf = true;
  auto d = r.Dream(o, nullptr, &start);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  const float source = r.Q(d->table, LearningFrame(), {}, kA);
  EXPECT_NEAR(source, 1.0f, 1e-3);
  // The neighbour is worth what its only source is worth; had it taken the
  // source's change it would stand at 0 + (1 - 2) = -1.
  EXPECT_NEAR(r.Q(d->table, near, {}, kA), source, 1e-5);
  EXPECT_EQ(r.Greedy(d->table, near, {}), kA);
}

TEST(DreamerTest, FadingMemoryCarriesASequenceOverToAnOlderDifference) {
  Recorder r(BehaviourSequenceConfig());
  r.Sequence({kA, kB, kC, kD}, Outcome::kSuccess);
  r.Start(kNoBall);  // X is an action the robot has done
  r.Step(kX, kNoBall);
  r.End(Outcome::kAborted);
  // Memory newest first: the taught state remembers C, B, A.
  ASSERT_EQ(r.Greedy(*r.learner().q_table(), kNoBall, {kC, kB, kA}), kD);

  DreamOptions o;
  o.max_passes = 100;
  auto off = r.Dream(o);
  ASSERT_TRUE(off.ok());
  EXPECT_NE(r.Greedy(off->table, kNoBall, {kC, kB, kX}), kD);

  o.fading_memory = true;
  auto on = r.Dream(o);
  ASSERT_TRUE(on.ok());
  EXPECT_EQ(r.Greedy(on->table, kNoBall, {kC, kB, kX}), kD);
  EXPECT_EQ(r.Greedy(on->table, kNoBall, {kC, kB, kA}), kD);
  // Only the oldest slot fades: a difference in a newer action still matters.
  EXPECT_NE(r.Greedy(on->table, kNoBall, {kC, kX, kA}), kD);
}

TEST(DreamerTest, ModelReplayCarriesARewardSeenOnceToTheFirstStep) {
  Recorder r(BehaviourSequenceConfig());
  r.Sequence({kA, kB, kC, kD}, Outcome::kSuccess);
  // One-step SARSA and one pass from an empty table: replay alone moves only the
  // last step.
  TdParams params = r.config().td;
  params.lambda = 0;
  const QTable empty(r.learner().actions().size());
  DreamOptions o;
  o.max_passes = 1;
  auto replay = r.Dream(o, &params, &empty);
  ASSERT_TRUE(replay.ok());
  EXPECT_GT(r.Q(replay->table, kNoBall, {kC, kB, kA}, kD), 0.0f);
  EXPECT_EQ(r.Q(replay->table, kNoBall, {}, kA), 0.0f);
  EXPECT_EQ(replay->planning_updates, 0u);

  o.model_replay = true;
  auto planned = r.Dream(o, &params, &empty);
  ASSERT_TRUE(planned.ok());
  EXPECT_GT(planned->planning_updates, 0u);
  const double g = params.gamma;
  EXPECT_NEAR(r.Q(planned->table, kNoBall, {}, kA), g * g * g, 1e-5);
}

TEST(DreamerTest, CancelMidDreamLeavesTheInputUnchanged) {
  Recorder r(LearningTestConfig());
  RecordRandom(&r, 200, 3);
  const uint64_t before = r.learner().q_table()->Fingerprint();
  std::atomic<bool> cancel{false};
  int calls = 0;
  DreamOptions o;
  o.max_passes = 20;
  o.tolerance = 0;
  o.rbf = true;
  o.cancel = &cancel;
  o.progress = [&](const DreamProgress& p) {
    ++calls;
    EXPECT_EQ(p.pass, 1);
    EXPECT_EQ(p.episodes_done, 200u);
    EXPECT_GE(p.updates, 200u);
    EXPECT_GT(p.max_change, 0.0);
    cancel = true;
  };
  auto d = r.Dream(o);
  EXPECT_EQ(d.status().code(), StatusCode::kCancelled);
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(r.learner().q_table()->Fingerprint(), before);

  auto again = r.Dream(o);  // cancelled before it begins
  EXPECT_EQ(again.status().code(), StatusCode::kCancelled);
  EXPECT_EQ(calls, 1);
}

TEST(DreamerTest, ResultIsIdenticalForOneAndTwoThreads) {
  Recorder r(LearningTestConfig());
  RecordRandom(&r, 300, 11);
  DreamOptions o;
  o.max_passes = 15;
  o.rbf = true;
  o.fading_memory = true;
  o.model_replay = true;
  o.planning_updates = 2000;
  o.threads = 1;
  auto one = r.Dream(o);
  o.threads = 2;
  auto two = r.Dream(o);
  auto two_again = r.Dream(o);
  ASSERT_TRUE(one.ok() && two.ok() && two_again.ok());
  EXPECT_FALSE(one->table.Equals(*r.learner().q_table()));
  EXPECT_TRUE(one->table.Equals(two->table));
  EXPECT_TRUE(two->table.Equals(two_again->table));
  EXPECT_EQ(one->table.Fingerprint(), two->table.Fingerprint());
  EXPECT_EQ(one->passes, two->passes);
  EXPECT_EQ(one->planning_updates, two->planning_updates);
}

TEST(DreamerTest, ADreamOverNoEpisodesIsANoOp) {
  Recorder r(LearningTestConfig());
  RecordRandom(&r, 20, 5);
  const std::vector<DreamEpisode> none;
  auto d = Dream(r.learner().state_space(), r.learner().reward_model(), r.config().td,
                 *r.learner().q_table(), none, DreamOptions{});
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->episodes, 0u);
  EXPECT_EQ(d->updates, 0u);
  EXPECT_EQ(d->passes, 0);
  EXPECT_TRUE(d->table.Equals(*r.learner().q_table()));

  DreamOptions o;
  o.filter.modes = {"no such mode"};
  auto filtered = r.Dream(o);
  ASSERT_TRUE(filtered.ok());
  EXPECT_EQ(filtered->updates, 0u);
  EXPECT_TRUE(filtered->table.Equals(*r.learner().q_table()));
}

TEST(DreamerTest, FilterSelectsByOutcomeTimeAndMode) {
  Recorder r(BehaviourSequenceConfig());
  const struct {
    Outcome outcome;
    int64_t time;
    const char* mode;
    std::vector<ActionId> actions;
  } kEpisodes[] = {{Outcome::kSuccess, 100, "teach", {kA}},
                   {Outcome::kFailure, 200, "online", {kA, kB}},
                   {Outcome::kAborted, 300, "online", {kA, kB, kC}},
                   {Outcome::kSuccess, 400, "combined", {kA, kB, kC, kX}}};
  for (const auto& e : kEpisodes) r.Sequence(e.actions, e.outcome, e.time, e.mode);
  auto run = [&](EpisodeFilter f) {
    DreamOptions o;
    o.max_passes = 1;
    o.filter = std::move(f);
    auto d = r.Dream(o);
    EXPECT_TRUE(d.ok());
    return std::make_pair(d->episodes, d->transitions);
  };
  using P = std::pair<size_t, uint64_t>;
  EpisodeFilter f;
  EXPECT_EQ(run(f), P(4, 10));
  f.outcomes = {Outcome::kSuccess};
  EXPECT_EQ(run(f), P(2, 5));
  f.since_micros = 250;
  EXPECT_EQ(run(f), P(1, 4));
  f.outcomes.clear();
  EXPECT_EQ(run(f), P(2, 7));
  f = EpisodeFilter{};
  f.modes = {"online"};
  EXPECT_EQ(run(f), P(2, 5));
}

TEST(DreamerTest, RefusesBadOptionsAndBadEpisodes) {
  Recorder r(LearningTestConfig());
  RecordRandom(&r, 5, 2);
  DreamOptions o;
  o.rbf_width = {1, 1};
  EXPECT_EQ(r.Dream(o).status().code(), StatusCode::kInvalidArgument);
  o = DreamOptions{};
  o.fading_decay = 0;
  EXPECT_EQ(r.Dream(o).status().code(), StatusCode::kInvalidArgument);
  const QTable wrong(3);
  EXPECT_EQ(r.Dream(DreamOptions{}, nullptr, &wrong).status().code(),
            StatusCode::kInvalidArgument);

  r.episodes()[2].steps[0].raw.pop_back();
  auto d = r.Dream(DreamOptions{});
  EXPECT_EQ(d.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(d.status().message().find("episode 2 step 0"), std::string::npos)
      << d.status().message();
  r.episodes()[2].steps[0].raw.push_back(0);
  r.episodes()[3].steps[0].action = ActionId::kSingHappySong;  // not enabled
  EXPECT_EQ(r.Dream(DreamOptions{}).status().code(), StatusCode::kInvalidArgument);
}

TEST(DreamerTest, ReplaceTableInstallsADreamMidEpisode) {
  Recorder r(BehaviourSequenceConfig());
  r.Sequence({kA, kD}, Outcome::kSuccess);
  TdLearner& l = r.learner();
  EXPECT_EQ(l.ReplaceTable(QTable(3)).code(), StatusCode::kInvalidArgument);

  // Mid-episode, with live traces pointing into the old table.
  ASSERT_TRUE(l.Observe(kNoBall).ok());
  ASSERT_TRUE(l.Act(kB, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l.Observe(kNoBall).ok());
  ASSERT_TRUE(l.Act(kC, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l.Observe(kNoBall).ok());
  ASSERT_FALSE(l.traces().empty());
  DreamOptions o;
  o.max_passes = 50;
  auto d = r.Dream(o);
  ASSERT_TRUE(d.ok());
  ASSERT_TRUE(l.ReplaceTable(d->table).ok());
  EXPECT_TRUE(l.q_table()->Equals(d->table));
  ASSERT_TRUE(l.Act(kX, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l.Observe(kNoBall).ok());
  l.EndEpisode();

  // Reward states stay marked in a table that never saw them.
  ASSERT_TRUE(l.ReplaceTable(QTable(l.actions().size())).ok());
  ASSERT_TRUE(l.Observe(kNoBall).ok());
  ASSERT_TRUE(l.Act(kA, ActionSource::kPolicy).ok());
  ASSERT_TRUE(l.Observe(kNoBall).ok());
  ASSERT_TRUE(l.Act(kD, ActionSource::kPolicy).ok());
  auto end = l.Observe(kBall);
  ASSERT_TRUE(end.ok());
  EXPECT_TRUE(end->episode_ended);
  EXPECT_EQ(end->outcome, Outcome::kSuccess);
}

}  // namespace
}  // namespace aibo::learning
