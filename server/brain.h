// Brain: the one owner of the learner, its reward model and the episode, and
// the modes that decide who acts (thesis section 4.3; see mode.h).
//
// Its methods take and give the server's own values (brain_types.h), never the
// wire's; the services convert (proto_convert.h). Where the brain sits among
// aibod's threads and the other processes, and a frame's and a praise's way
// through it: docs/ARCHITECTURE.md.
//
// Threading: every method marked "on the strand" must run on strand(); gRPC
// handlers reach them with Post(). Channels (the robot link, the teleop client)
// are called back on the strand and must queue writes themselves.
//
// A step: a sensor frame arrives -> the learner observes it (learning the
// transition if an action was in flight and finished) -> the next action is
// chosen (policy, or a person's queued command) and sent. An action the robot
// does not finish within action_timeout is a fault: it is reported, the robot
// stopped, and the learner interrupted so nothing is learnt across it. A lost
// or dropped robot link interrupts likewise.
//
// Acknowledgement after commit (DESIGN.md, "the log is the truth"): whatever
// tells a person or a client that something was learnt or changed - the teleop
// updates for an action taken, a step, feedback, a rejection of an event the
// store could not keep, and the replies to mode changes, reward and episode
// deletions - goes out only once the driver's acknowledgement for its record
// arrives (posted back to the strand from the store's writer thread). A failed
// append answers with the store's error and leaves Status.store_health showing
// it. The robot's commands do not wait: the next action (the policy's or a
// person's) and stops are sent at once, so the robot loop never waits for an
// fsync. That command is not an acknowledgement to a person; if aibod dies
// before the record commits, the robot did something the log does not show, and
// recovery starts the next episode from a fresh frame - nothing acknowledged is
// lost, and nothing is learnt across the gap.
#ifndef AIBO_SERVER_BRAIN_H_
#define AIBO_SERVER_BRAIN_H_

#include <array>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "learning/learner_config.h"
#include "server/brain_types.h"
#include "server/learner_driver.h"
#include "server/mode.h"

namespace aibo::server {

class DreamJob;
struct DreamJobProgress;
struct Metrics;

// The robot side, as the brain sees it. Called on the strand.
class RobotChannel {
 public:
  virtual ~RobotChannel() = default;
  virtual void Send(const RobotCommand& command) = 0;
  virtual std::string peer() const = 0;
};

// The teleop client holding the lease. Called on the strand.
class TeleopChannel {
 public:
  virtual ~TeleopChannel() = default;
  virtual void Send(const TeleopUpdate& update) = 0;
  // Ends the stream with `status`; no Send after.
  virtual void Close(const Status& status) = 0;
  virtual std::string peer() const = 0;
};

struct BrainOptions {
  learning::LearnerConfig learner;
  uint64_t seed = 1;
  const learning::Clock* clock = nullptr;  // not owned; null: the system clock
  std::chrono::milliseconds lease_timeout{500};
  std::chrono::milliseconds action_timeout{5000};
  // Voice ids that praise / scold (the thesis's "Good AIBO!" / "Don't do that!").
  std::vector<int> praise_voice_ids;
  std::vector<int> scold_voice_ids;
  bool touch_feedback = true;  // head pat praises, back press scolds
  // A touch of a sensor this soon after its last report is the same press held
  // (one feedback per press); 0: every report counts.
  std::chrono::milliseconds touch_debounce{500};
  // Feedback this soon after the robot ended an episode itself, before the
  // episode begun since has completed a step, judges that ending
  // (Learner::JudgeEnding); 0: never.
  std::chrono::milliseconds ending_feedback{1500};
  Mode initial_mode = Mode::kIdle;
  // What a dream does unless Control.StartDreaming says otherwise.
  learning::DreamOptions dreaming;
  // Builds the learner and what records it; null: MakeUnrecordedDriver.
  DriverFactory driver_factory;
  EventPublisher* events = nullptr;  // not owned; required
  Metrics* metrics = nullptr;        // not owned; required
};

class Brain {
 public:
  // INVALID_ARGUMENT when the learner config is invalid.
  static StatusOr<std::unique_ptr<Brain>> Create(boost::asio::io_context& io,
                                                 BrainOptions options);
  ~Brain();

  boost::asio::strand<boost::asio::io_context::executor_type>& strand() {
    return strand_;
  }
  template <typename F>
  void Post(F&& f) {
    boost::asio::post(strand_, std::forward<F>(f));
  }

  // --- All below: on the strand. ---

  // FAILED_PRECONDITION naming the holder when another link is attached.
  Status AttachRobot(RobotChannel* channel);
  void DetachRobot(RobotChannel* channel);
  void OnBridgeMessage(RobotChannel* channel, const BridgeEvent& message);

  // FAILED_PRECONDITION naming the holder when another client holds the lease.
  Status AttachTeleop(TeleopChannel* channel);
  void DetachTeleop(TeleopChannel* channel);
  void OnTeleopRequest(TeleopChannel* channel, const TeleopCommand& request);

  // Runs later on the strand (never inside the call that takes it) with the
  // commit result of the records a call made.
  using Committed = std::function<void(const Status&)>;

  // Returns the previous mode. INVALID_ARGUMENT for an unknown name,
  // FAILED_PRECONDITION with the reason for a refused transition. On success
  // `committed` reports the commit of what the change recorded (an interrupted
  // action), or OK when it recorded nothing.
  StatusOr<Mode> SetMode(std::string_view name, Committed committed = {});
  Mode mode() const { return mode_; }

  // What Control.GetStatus reports.
  StatusInfo Summary() const;
  // The learner's own values (after a restart, what the log recorded) and the
  // sensors' discretization.
  ParamsInfo Params() const;
  // INVALID_ARGUMENT naming the field; FAILED_PRECONDITION for a state-space
  // change without reset_table or on a learner without live parameters.
  // On success `committed` reports the commit of the change's record.
  Status SetParams(const ParamsChange& change, Committed committed = {});
  // INVALID_ARGUMENT naming the sensor for a bad query state.
  StatusOr<PolicyAnswer> Query(const PolicyQuery& query);
  // The reward model's entries.
  std::vector<RewardEntryInfo> RewardEntries() const;
  // NOT_FOUND for an unknown id; on success `committed` reports the commit.
  Status DeleteRewardEntry(uint64_t id, Committed committed = {});
  // What Policy.ListAmbiguities answers: a function that reads the log
  // (blocking, on any thread; it keeps what it reads alive by itself) and finds
  // the final entries judged both ways, in the reward model and state space as
  // they are now (copied here). FAILED_PRECONDITION without a store.
  using AmbiguityQuery = std::function<StatusOr<AmbiguityList>()>;
  StatusOr<AmbiguityQuery> Ambiguities() const;
  // What reads the stored episodes (on any thread; it keeps the store alive by
  // itself, so viewers read off the strand). Never null; without a store it
  // answers FAILED_PRECONDITION.
  EpisodesFn Episodes() const { return driver_->Episodes(); }
  // Re-derives the learner without the episode (blocking; durable on return).
  // NOT_FOUND, or FAILED_PRECONDITION for the episode in progress, naming it.
  Status DeleteEpisode(uint64_t id);
  // What writes the log for Control.Export; null without a store. The result
  // may be used on any thread.
  ExportFn Exporter() const { return driver_->Exporter(); }
  StatusOr<uint64_t> Snapshot();

  // Dreaming (offline mode). Starts a dream over the stored episodes on a copy
  // of the learner (the request's unset fields take BrainOptions::dreaming);
  // `observer` hears its progress on the strand, last a message with done set
  // that says whether the table was installed. The dream goes on if the
  // observer's client goes away. INVALID_ARGUMENT naming a bad field;
  // FAILED_PRECONDITION outside offline mode, while a dream runs, without a
  // store, or for a learner without a Q-table. While a dream runs, whatever
  // would change the learner (parameters, reward-entry and episode deletions,
  // leaving offline) is refused, and the table is installed only if the
  // learner is still as the dream found it.
  using DreamObserver = std::function<void(const DreamProgress&)>;
  Status StartDream(const DreamRequest& request, DreamObserver observer);
  // Cancels the running dream (it ends with phase "cancelled", the table
  // untouched); false when none runs.
  bool CancelDream();
  bool dreaming() const { return dream_ != nullptr; }

  // Live-safe settings (SIGHUP).
  void SetTimeouts(std::chrono::milliseconds lease, std::chrono::milliseconds action);
  // Stops the robot, ends the lease, flushes the sink. The learner stays.
  void Quiesce();

  learning::Learner& learner() { return driver_->learner(); }
  const learning::LearnerConfig& learner_config() const { return config_; }

 private:
  Brain(boost::asio::io_context& io, BrainOptions options,
        std::unique_ptr<LearnerDriver> driver);

  void OnFrame(const SensorFrame& frame);
  void OnFinished(uint64_t command_id, bool ok, const std::string& error);
  // Chooses (or takes the person's queued command) and sends it, if the mode
  // and the robot allow.
  void NextAction();
  // Records a person's command (answering request `seq` once committed) and
  // sends it.
  Status PersonAction(learning::ActionId action, uint64_t seq);
  // Queues a person's command (request `seq`, answered Queued at once) to go
  // when the robot can take it: once the action in flight has finished, or,
  // when the episode has no frame yet (feedback has just ended the last),
  // once its first frame came; dropped, its client told, when none came
  // within the lease. Replaces a command queued before.
  void QueueCommand(learning::ActionId action, uint64_t seq);
  // Forgets the queued command, if any; its client, if still attached, gets
  // `why` as the answer to its request.
  void DropQueuedCommand(const Status& why);
  // Sends an action already recorded to the robot; fills `update` (sent to the
  // teleop client once the record commits) with what was taken.
  void Dispatch(learning::ActionId action, learning::ActionSource source,
                std::span<const float> probabilities, uint64_t seq, TeleopUpdate* update);
  // Abandons the action in flight: stop the robot, no transition learnt.
  // `committed` (if set) gets the commit of the interrupt record, or OK when
  // there was nothing to interrupt.
  void Interrupt(const std::string& why, Committed committed = {});
  StatusOr<learning::FeedbackResult> Feedback(bool positive, const std::string& cause,
                                              uint64_t seq);
  // Feedback soon after the robot ended an episode itself (see
  // BrainOptions::ending_feedback): judges that ending; the running episode goes on.
  StatusOr<learning::FeedbackResult> JudgeEnding(bool positive, const std::string& cause,
                                                 uint64_t seq);
  // The Reward event: a reward earned in `episode` at `state`, and why.
  void PublishReward(uint64_t episode, uint64_t state, const learning::Reward& reward,
                     const std::string& cause);
  // Counts feedback that was learnt, publishes its reward event (its cause:
  // "praise: " or "scold: " + `cause`) and fills `update`'s answer to `seq`.
  void AnnounceFeedback(const learning::FeedbackResult& r, bool positive,
                        const std::string& cause, uint64_t seq, TeleopUpdate* update);
  // Publishes AmbiguityFound when feedback `r` made its entry two-sided.
  void AnnounceAmbiguity(const learning::FeedbackResult& r, bool positive);
  // FAILED_PRECONDITION naming `what` while a dream runs.
  Status RefuseWhileDreaming(const std::string& what) const;
  void OnDreamProgress(uint64_t id, const DreamJobProgress& progress);
  void OnDreamDone(uint64_t id, StatusOr<learning::DreamResult> result);
  // Sends the dream's last message and forgets its observer.
  void EndDream(DreamProgress last);
  DreamProgress DreamMessage() const;
  void EndEpisode(learning::Outcome outcome, uint64_t seq);
  // The driver acknowledgement that runs `then` on the strand; a failure is
  // also published as a store fault.
  DriverAck OnCommit(Committed then);
  // Sends `update` (when it has a kind) to the teleop client attached now, once
  // committed; on failure the client gets a rejection of request `seq` instead.
  DriverAck TeleopReply(std::shared_ptr<TeleopUpdate> update, uint64_t seq);
  void ArmLease();
  void OnLeaseExpired();
  void Publish(BrainEvent event);
  void Fault(const std::string& what, const std::string& message, uint64_t command_id);
  void PublishLink();
  int64_t NowMicros() const;
  // True when a report of `sensor` continues a press already counted (within
  // touch_debounce of its last report); notes the report either way.
  bool TouchHeld(BridgeEvent::Touch::Sensor sensor);

  boost::asio::strand<boost::asio::io_context::executor_type> strand_;
  BrainOptions options_;
  learning::LearnerConfig config_;
  std::unique_ptr<learning::Clock> own_clock_;
  const learning::Clock* clock_;
  std::unique_ptr<LearnerDriver> driver_;
  std::chrono::steady_clock::time_point started_;

  Mode mode_;
  RobotChannel* robot_ = nullptr;
  bool robot_lost_ = false;
  TeleopChannel* teleop_ = nullptr;
  uint64_t teleop_generation_ = 0;  // changes with every attach and detach
  boost::asio::steady_timer lease_timer_;
  uint64_t lease_generation_ = 0;

  // The action command the robot is performing, if any.
  uint64_t next_command_id_ = 1;
  uint64_t in_flight_ = 0;  // command id; 0: none
  learning::ActionSource in_flight_source_ = learning::ActionSource::kPolicy;
  boost::asio::steady_timer action_timer_;
  std::optional<learning::ActionId> queued_command_;  // a person's, waiting its turn
  uint64_t queued_seq_ = 0;
  // Bounds a queued command's wait for an episode's first frame.
  boost::asio::steady_timer queue_timer_;
  uint64_t queue_generation_ = 0;  // changes with every command queued

  // The dream running, if any, and what it started from.
  std::unique_ptr<DreamJob> dream_;
  DreamObserver dream_observer_;
  uint64_t dream_id_ = 0;
  uint64_t dream_fingerprint_ = 0;
  uint64_t dream_upto_ = 0;
  learning::DreamOptions dream_options_;
  std::unique_ptr<DreamJobProgress> dream_progress_;

  learning::Choice choice_;
  std::vector<double> raw_;
  uint64_t steps_total_ = 0;
  std::chrono::steady_clock::time_point frame_arrived_;
  // The last episode the robot ended itself, and when (the clock's micros).
  struct SelfEnding {
    uint64_t episode = 0;
    int64_t at_micros = 0;
    bool judged = false;
  };
  std::optional<SelfEnding> self_ending_;
  bool in_frame_ = false;  // NextAction runs in answer to a frame (latency metric)
  // When each touch sensor (BridgeEvent::Touch::Sensor) was last reported (the
  // clock's micros).
  std::array<std::optional<int64_t>, 4> last_touch_micros_;
};

}  // namespace aibo::server

#endif  // AIBO_SERVER_BRAIN_H_
