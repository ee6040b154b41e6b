// A seeded synthetic world and a learner config for the storage tests, the
// crash driver and the storage benchmark: a pink-ball flag and a distance
// reading, driven through a Recorder with policy choices, person commands,
// praise, scolding, judgements of endings the robot reached itself, episode
// ends, interrupts and reward-entry removals.
#ifndef AIBO_TESTS_STORAGE_WORLD_H_
#define AIBO_TESTS_STORAGE_WORLD_H_

#include <cstdint>
#include <vector>

#include "learning/learner_config.h"
#include "learning/rng.h"
#include "storage/recorder.h"

namespace aibo::storage::testing {

inline learning::LearnerConfig TestConfig(int memory = 3) {
  learning::LearnerConfig c;
  c.sensors.push_back({"Pink_Ball", *learning::Discretizer::Integer(0, 1), std::nullopt});
  c.sensors.push_back({"Distance",
                       *learning::Discretizer::Edges(100, 900, {300, 500, 700}),
                       std::nullopt});
  c.memory_length = memory;
  return c;
}

// The raw values of one frame for TestConfig(): the ball seen or not, and a
// distance in [100, 900].
inline std::vector<double> RandomFrame(learning::Rng* rng) {
  const double ball = static_cast<double>(rng->Next() % 2);
  const double distance = 100.0 + static_cast<double>(rng->Next() % 801);
  return {ball, distance};
}

class World {
 public:
  explicit World(uint64_t seed) : rng_(seed) {}

  std::vector<double> Frame() { return RandomFrame(&rng_); }

  // One step of a person raising the robot: a frame, then an action or feedback.
  // Returns the first error; `done` acknowledges each record appended.
  Status Step(Recorder* rec, const AckCallback& done) {
    std::vector<double> raw = Frame();
    AIBO_ASSIGN_OR_RETURN(learning::StepResult s, rec->Observe(raw, done));
    if (s.episode_ended) {
      // The robot ended the episode itself; a person who saw it may judge it.
      const uint64_t judge = rng_.Next() % 4;
      if (judge < 2) return rec->JudgeEnding(judge == 0, done).status();
      return Status::Ok();
    }
    const uint64_t roll = rng_.Next() % 1000;
    if (roll < 30) return rec->Praise(done).status();
    if (roll < 60) return rec->Scold(done).status();
    if (roll < 75) return rec->EndEpisode(learning::Outcome::kAborted, done);
    if (roll < 85) return rec->Interrupt(done);
    if (roll < 90) {
      auto entries = rec->learner().reward_model().List();
      if (!entries.empty()) {
        AIBO_RETURN_IF_ERROR(
            rec->RemoveRewardEntry(entries[rng_.Next() % entries.size()].id, done));
      }
    }
    if (roll < 300) {
      const auto& actions = rec->learner().actions();
      return rec->Act(actions.at(static_cast<int>(rng_.Next() % actions.size())),
                      learning::ActionSource::kPerson, done);
    }
    return rec->Choose(done).status();
  }

 private:
  learning::Rng rng_;
};

}  // namespace aibo::storage::testing

#endif  // AIBO_TESTS_STORAGE_WORLD_H_
