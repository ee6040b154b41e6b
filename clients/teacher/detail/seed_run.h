// SeedRun: one seed of a scenario on the real processes (session.h's RunSeed),
// internal to the teacher. One class, its jobs in their own files: the
// processes (processes.cc), the aibod client (aibod_client.cc), the world
// client (world_client.cc), the scripted person (scripted_person.cc) and the
// episode protocol that drives them (episode_protocol.cc).
//
// Runs on the seed's thread; two threads of its own read the event and teleop
// streams into Inboxes, and a third sends the teleop heartbeat (SendTeleop is
// safe from it). The destructor stops everything it started.
#ifndef AIBO_CLIENTS_TEACHER_DETAIL_SEED_RUN_H_
#define AIBO_CLIENTS_TEACHER_DETAIL_SEED_RUN_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "aibo/v1/policy.grpc.pb.h"
#include "aibo/v1/sim.grpc.pb.h"
#include "aibo/v1/teleop.grpc.pb.h"
#include "clients/teacher/judge.h"
#include "clients/teacher/policy_choice.h"
#include "clients/teacher/report.h"
#include "clients/teacher/scenario.h"
#include "clients/teacher/session.h"
#include "common/child_process.h"
#include "common/inbox.h"
#include "common/mutex.h"
#include "common/rng.h"
#include "common/status.h"
#include "common/thread_annotations.h"

namespace aibo::teacher::detail {

namespace v1 = aibo::v1;
using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

// What one evaluation or training episode came to.
struct EpisodeOutcome {
  Verdict verdict;
  int commands = 0;
  bool feedback = false;
  bool wrong = false;
  bool removed = false;   // the person deleted the final entry the robot ended at
  bool judged = false;    // the person judged the ending the robot reached itself
  bool late = false;      // the praise or scolding reached a later step than judged
  bool restated = false;  // it reached the judged step, in another state
};

class SeedRun {
 public:
  explicit SeedRun(const SeedOptions& o)
      : o_(o), s_(*o.scenario), judge_(&s_.behaviour), rng_(o.seed * 7919 + 17) {}
  ~SeedRun() { Shutdown(); }

  StatusOr<SeedResult> Run();

 private:
  // One episode in progress: what RunEpisode's steps share.
  struct Episode {
    PhaseKind kind = PhaseKind::kTeach;
    const BallPlacement* ball = nullptr;
    uint64_t id = 0;  // aibod's number for it
    bool teach = false, evaluate = false, combined = false;
    EpisodeOutcome out;
    bool correcting = false;  // a person's correction is on its way
    std::string performed;    // its actions, as the episode log shows them
    uint32_t steps = 0;       // steps taken so far
  };
  // How one step was taken.
  struct Step {
    int action = -1;
    bool by_person = false;
    PolicyChoice choice = PolicyChoice::kUnknown;  // how the policy chose
    bool learner_ended = false;                    // the step ended the episode
  };
  // The person's view of a step.
  struct StepVerdict {
    Senses after;                  // what the robot sensed after it
    Verdict verdict;               // the episode's, once done()
    Verdict::Kind step_verdict{};  // the step's own
    bool tolerated = false;        // a robot's choice not held against it
    int wanted = -1;               // what the person wanted (when judging endings)
  };

  // The processes (processes.cc).
  Status StartProcesses();
  void Shutdown();

  // The aibod client (aibod_client.cc).
  Status Connect();
  Status SetMode(const std::string& mode);
  Status Dream(const DreamSettings& d);
  // Returns the seq the request was sent with.
  uint64_t SendTeleop(v1::TeleopRequest r) EXCLUDES(teleop_mu_);
  // Processes events until `done` or the timeout; false on timeout.
  bool Pump(const std::function<bool()>& done, milliseconds timeout);
  // As Pump, for a wait on the robot's step: in lockstep it also releases the
  // action the world holds (once), which is the step's. A step that does not
  // move the robot is never held, and is not released.
  StatusOr<bool> PumpStep(const std::function<bool()>& done, milliseconds timeout);
  void Handle(const v1::Event& e);
  std::optional<Senses> SensesAt(uint64_t episode, uint32_t step) const;
  Status Cancelled() const;

  // The world client (world_client.cc).
  // Lockstep (world.speed = "max"): turns it on (it stays on for the run),
  // releasing the held action when `release`; the reply is the world's state.
  StatusOr<v1::LockstepReply> Lockstep(bool release);
  StatusOr<v1::GroundTruth> Truth();
  WorldFacts FactsOf(const v1::GroundTruth& g) const;
  Status PlaceBall(const BallPlacement& ball);
  // Resets the world for an episode and waits until the learner's state is it.
  Status PrepareWorld(const BallPlacement* ball);

  // The scripted person (scripted_person.cc).
  const BallPlacement* ChooseBall(PhaseKind kind, int index);
  // Gives final feedback to the episode's judged step.
  // judged_step: the step whose state (judged_state) the person judged.
  StatusOr<bool> GiveFeedback(bool positive, uint64_t episode, uint32_t judged_step,
                              uint64_t judged_state, EpisodeOutcome* out);
  // The person's feedback as given: reversed at teacher.wrong_feedback (and
  // marked so in `out`).
  bool AsGiven(bool positive, EpisodeOutcome* out);
  // Returns the request's seq: aibod's answer to it carries the same one.
  uint64_t SendPraiseOrScold(bool positive);
  // Praises or scolds the ending the robot reached itself in `episode`
  // (teacher.judge_endings).
  Status JudgeEnding(bool positive, uint64_t episode, EpisodeOutcome* out);
  // Deletes the final entry the robot ended `episode` at after `steps` actions,
  // the last being `action` (teacher.remove_wrong_endings).
  Status RemoveEnding(uint64_t episode, uint32_t steps, int action, bool robot_positive,
                      EpisodeOutcome* out);

  // The episode protocol (episode_protocol.cc), in the order it runs.
  StatusOr<EpisodeOutcome> RunEpisode(PhaseKind kind, const BallPlacement* ball);
  StatusOr<Episode> BeginEpisode(PhaseKind kind, const BallPlacement* ball);
  // The person teaches the next step by a command; false (and the verdict
  // set) when no rule says what to teach.
  StatusOr<bool> TeachStep(Episode* ep, const Senses& before, Step* step);
  // The robot takes the next step itself; false (and the verdict set) when
  // the episode ended without one.
  StatusOr<bool> FollowRobotStep(Episode* ep, Step* step);
  StatusOr<StepVerdict> JudgeStep(Episode* ep, const Senses& before, const Step& step);
  // The person's last word on a finished episode: judging or removing the
  // robot's own ending, final feedback, or "episode done".
  Status EndEpisode(Episode* ep, const Step& step, const StepVerdict& v);
  // Between steps: the person speaks, places the ball, corrects a wrong choice.
  Status BetweenSteps(Episode* ep, const Senses& after);
  StatusOr<EpisodeOutcome> FinishEpisode(const Episode& ep);

  const SeedOptions& o_;
  const Scenario& s_;
  // At max speed the world waits for the person to judge each step.
  const bool lockstep_ = s_.world.speed == 0;
  Judge judge_;
  Rng rng_;
  std::string dir_;

  std::unique_ptr<ChildProcess> sim_, aibod_, bridge_;
  std::string robot_addr_, control_addr_, aibod_addr_;
  std::unique_ptr<v1::Control::Stub> control_;
  std::unique_ptr<v1::SimWorld::Stub> world_;
  std::unique_ptr<v1::Teleop::Stub> teleop_stub_;
  std::unique_ptr<v1::Events::Stub> events_stub_;
  std::unique_ptr<v1::Policy::Stub> policy_;

  // Events: read on their own thread, handled on the seed's thread.
  grpc::ClientContext events_ctx_;
  std::unique_ptr<grpc::ClientReader<v1::Event>> events_;
  std::thread events_reader_;
  Inbox<v1::Event> event_inbox_;
  Senses latest_frame_;
  std::map<std::pair<uint64_t, uint32_t>, std::pair<Senses, uint64_t>> senses_at_;
  std::map<uint64_t, v1::Outcome> ended_;
  std::map<uint64_t, uint32_t> steps_in_;  // transitions seen per episode
  uint64_t last_episode_ = 0;
  uint64_t frames_ = 0, states_ = 0;
  std::deque<v1::ActionChosen> chosen_;

  // Teleop: one stream held for the whole run, renewed by a heartbeat.
  grpc::ClientContext teleop_ctx_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::TeleopRequest, v1::TeleopUpdate>> teleop_;
  std::thread teleop_reader_, heartbeat_;
  // Serialises writes on teleop_ (the seed's thread and the heartbeat's); the
  // reader thread only reads, which gRPC allows alongside.
  Mutex teleop_mu_;
  Inbox<v1::TeleopUpdate> teleop_inbox_;
  std::atomic<bool> stopping_{false};
  uint64_t seq_ GUARDED_BY(teleop_mu_) = 1;

  SeedResult result_;
  RoundRow row_;
  std::ofstream episode_log_;  // one line per episode, for a person to read
};

}  // namespace aibo::teacher::detail

#endif  // AIBO_CLIENTS_TEACHER_DETAIL_SEED_RUN_H_
