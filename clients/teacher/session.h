// Session: one seed of a scenario on the real processes. Starts aibo-sim
// (SimWorld control on), aibod (a fresh state directory, the scenario's
// [learner]) and rcode-bridge between them on free loopback ports, then plays
// the person through the protocol's rounds: teaching by Teleop commands,
// online and combined episodes with final feedback, dreaming, and evaluation
// episodes that it only judges (it ends them with "episode done", which
// teaches nothing). Stops the processes by pid when done.
//
// RunSeed blocks; several may run at once on different threads (each has its
// own processes and ports).
#ifndef AIBO_CLIENTS_TEACHER_SESSION_H_
#define AIBO_CLIENTS_TEACHER_SESSION_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "clients/teacher/report.h"
#include "clients/teacher/scenario.h"
#include "common/status.h"

namespace aibo::teacher {

struct Binaries {
  std::string aibod;
  std::string sim;
  std::string bridge;
  std::string actions;  // the bridge's action map (deploy/actions-ers210.toml)
};

struct SeedOptions {
  const Scenario* scenario = nullptr;  // not owned
  uint64_t seed = 1;
  Binaries binaries;
  // Created if missing; holds the aibod config, its store and the logs.
  std::string work_dir;
  // Called after every episode (from the seed's thread).
  std::function<void()> on_episode;
  const std::atomic<bool>* cancel = nullptr;  // not owned; may be null
};

struct SeedResult {
  std::vector<RoundRow> rows;  // one per round
  // Praise or scolding that reached a later step than the one judged, and
  // that reached the judged step in another state (a frame within the step,
  // as the robot stood, had changed what the learner sensed).
  int late_feedback = 0;
  int restated_feedback = 0;
  // Final entries the person deleted after disagreeing with the robot's own
  // ending (teacher.remove_wrong_endings), and wrong endings whose entry was
  // not listed (the robot's last transition was not seen whole).
  int endings_removed = 0;
  int endings_unmatched = 0;
  // Endings the person judged after the robot reached them itself
  // (teacher.judge_endings), and endings not judged because the next episode
  // had moved on when the person got to it (EndingStillOpen).
  int endings_judged = 0;
  int endings_missed = 0;
  // Lockstep (world.speed = "max"): the robot's actions the world held until
  // the person had judged the step before, then finished.
  uint64_t held_actions = 0;
};

// Episodes one seed runs (for progress bars).
int EpisodesPerSeed(const Scenario& scenario);

// The config file aibod runs with for `seed`: the daemon settings the
// scripted person needs (touch and voice feedback, the seed, how long an
// ending waits for judgement) followed by the scenario's [learner].
std::string AibodConfig(const Scenario& scenario, uint64_t seed);

// Asks aibod itself (`aibod --print-config`) whether it takes the config a
// seed would run with, so a [learner] it refuses (a sensor name misspelt in
// fill_unvisited, alpha out of range) is reported before any process starts;
// then, once per dream phase, whether it takes that phase's options for this
// learner (an rbf_width with one width too few, a negative width), as the
// phase's StartDreaming would ask it to. Every dream phase is checked, also
// those a run skips (the baseline learner, protocol.dream = false).
// INVALID_ARGUMENT with aibod's own message (for a phase, after the scenario
// file and the phase: "x.toml: protocol.phase[3] (dream): rbf_width lists 3
// widths for 5 sensors ..."); NOT_FOUND when `aibod` does not exist; INTERNAL
// when it fails otherwise.
Status CheckAibodConfig(const Scenario& scenario, const std::string& aibod);

// UNAVAILABLE / DEADLINE_EXCEEDED when a process does not come up (naming its
// log), FAILED_PRECONDITION when aibod refuses a phase (e.g. dreaming),
// CANCELLED when cancelled.
StatusOr<SeedResult> RunSeed(const SeedOptions& options);

}  // namespace aibo::teacher

#endif  // AIBO_CLIENTS_TEACHER_SESSION_H_
