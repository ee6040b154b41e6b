// The values the Brain takes and gives: what the robot link, the teleop client
// and the Control and Policy calls carry, in the server's own terms, so that the
// brain knows nothing of the wire. server/proto_convert.h converts them to and
// from the aibo.v1 messages (whose comments say what each field means).
//
// Plain values; safe to copy between threads.
#ifndef AIBO_SERVER_BRAIN_TYPES_H_
#define AIBO_SERVER_BRAIN_TYPES_H_

#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "common/status.h"
#include "learning/ambiguity.h"
#include "learning/learner.h"
#include "server/mode.h"

namespace aibo::server {

// --- The robot link ---

// One sensor's reading: the robot's raw integer, a value the bridge computed,
// the robot's text that did not parse as a number, or nothing.
struct SensorReading {
  std::string name;
  std::variant<std::monostate, int64_t, double, std::string> value;
};

// Every variable the bridge read in one poll.
struct SensorFrame {
  std::vector<SensorReading> values;
  int64_t robot_time_ms = 0;
  uint64_t seq = 0;  // echoed in a rejection
};

// What the bridge sends.
struct BridgeEvent {
  struct Finished {
    uint64_t command_id = 0;
    bool ok = false;
    std::string error;
  };
  struct Touch {
    enum class Sensor { kUnspecified, kHead, kBack, kChin };
    Sensor sensor = Sensor::kUnspecified;
  };
  struct Voice {
    int voice_id = 0;
  };
  struct Lost {
    std::string reason;
  };
  struct Back {};
  std::variant<std::monostate, SensorFrame, Finished, Touch, Voice, Lost, Back> kind;
};

// What the brain tells the robot.
struct RobotCommand {
  struct Act {
    uint64_t command_id = 0;
    learning::ActionId action = learning::ActionId::kDoNothing;
    uint32_t timeout_ms = 0;
  };
  struct Stop {
    std::string reason;
  };
  struct Rejection {
    StatusCode code = StatusCode::kOk;
    std::string message;
    uint64_t frame_seq = 0;
  };
  std::variant<Act, Stop, Rejection> kind;
};

// --- Teleop ---

// A request of the client holding the lease; `seq` is echoed in the answer.
struct TeleopCommand {
  struct Command {
    int action_id = 0;  // not yet checked
  };
  struct Praise {};
  struct Scold {};
  struct EpisodeDone {};
  struct Heartbeat {};
  struct Stop {};
  uint64_t seq = 0;
  std::variant<std::monostate, Command, Praise, Scold, EpisodeDone, Heartbeat, Stop> kind;
};

// What the brain tells the teleop client; `seq` is the request answered (0:
// unsolicited). An update without a kind is not sent.
struct TeleopUpdate {
  struct Accepted {
    uint64_t lease_timeout_ms = 0;
  };
  struct ActionTaken {
    learning::ActionId action = learning::ActionId::kDoNothing;
    learning::ActionSource source = learning::ActionSource::kPolicy;
    uint64_t command_id = 0;
  };
  struct StepTaken {
    uint64_t episode = 0;
    uint32_t step = 0;
    uint64_t state = 0;
    learning::ActionId action = learning::ActionId::kDoNothing;
    learning::RewardKind reward_kind = learning::RewardKind::kNone;
    double reward = 0;
    bool episode_ended = false;
  };
  struct Feedback {
    uint64_t episode = 0;
    uint64_t state = 0;
    uint64_t reward_entry = 0;
    learning::RewardKind verdict = learning::RewardKind::kNone;
    bool ending = false;
  };
  struct Rejected {
    StatusCode code = StatusCode::kOk;
    std::string message;
  };
  struct Queued {
    learning::ActionId action = learning::ActionId::kDoNothing;
  };
  struct Stopped {
    uint64_t command_id = 0;
    bool dropped_queued = false;
  };
  uint64_t seq = 0;
  std::variant<std::monostate, Accepted, ActionTaken, StepTaken, Feedback, Rejected,
               Queued, Stopped>
      kind;
};

// --- Control and Policy ---

struct StatusInfo {
  Mode mode = Mode::kIdle;
  bool robot_linked = false;
  std::string robot_peer;
  bool robot_lost = false;
  uint64_t episode = 0;
  uint32_t step = 0;
  uint64_t table_states = 0;
  uint64_t remote_control_entries = 0;
  uint64_t positive_final_entries = 0;
  uint64_t negative_final_entries = 0;
  // How consistent the person's praise and scolding are (RewardModel::Consistency)
  // and the counts it is estimated from; the lead a final entry needs to end
  // an episode by itself.
  double person_consistency = 0;
  uint64_t repeated_judgements = 0;
  uint64_t disagreements = 0;
  int lead_to_end = 0;
  std::string store_health;
  double uptime_s = 0;
  std::string teleop_holder;  // empty: no lease
  uint64_t fingerprint = 0;
  uint64_t steps_total = 0;
};

// The learner's parameters; an unset one is not known to the learner.
struct ParamsInfo {
  struct Sensor {
    std::string name;
    std::string kind;
    std::string description;
    int bins = 0;
  };
  std::optional<double> alpha, gamma, lambda, beta, remote_control_reward;
  int memory_length = 0;
  std::vector<Sensor> sensors;
};

// A change of parameters: the set fields change.
struct ParamsChange {
  std::optional<double> alpha, gamma, lambda, beta, remote_control_reward;
  std::optional<int> memory_length;
  bool sets_sensors = false;  // refused: discretization is set in the config file
  bool reset_table = false;
};

// A state given by value; unset: the robot's current state.
struct PolicyQuery {
  struct State {
    std::vector<SensorReading> sensors;
    std::vector<int> memory;  // action ids, newest first; not yet checked
  };
  std::optional<State> state;
  // A state by its key instead (as reward entries and events name it).
  std::optional<uint64_t> state_key;
};

// A reward-model entry with its action resolved (-1: not keyed on one).
struct RewardEntryInfo {
  learning::RewardEntry entry;
  int action_id = -1;

  // `e` with its action column resolved through `actions`.
  static RewardEntryInfo Of(const learning::RewardEntry& e,
                            const learning::ActionSet& actions) {
    return RewardEntryInfo{e, e.keyed_on_transition && e.key.action >= 0
                                  ? static_cast<int>(actions.at(e.key.action))
                                  : -1};
  }
};

// A final entry judged both ways (Policy.ListAmbiguities); `entry` is
// report.entry with its action resolved.
struct AmbiguityInfo {
  RewardEntryInfo entry;
  learning::AmbiguityReport report;
};
struct AmbiguityList {
  std::vector<AmbiguityInfo> ambiguities;
  uint64_t judgements = 0;  // read from the log
  uint64_t skipped = 0;     // in episodes recorded under another configuration
};

struct PolicyAnswer {
  learning::Explanation explanation;        // its rewards are given in `rewards`
  std::vector<learning::ActionId> actions;  // the enabled ones, as explanation.q
  std::vector<RewardEntryInfo> rewards;
};

// A dream's settings; unset fields take BrainOptions::dreaming.
struct DreamRequest {
  uint32_t sweeps = 0;  // 0: unset
  std::optional<double> tolerance;
  int64_t since_us = 0;       // 0: unset
  std::vector<int> outcomes;  // not yet checked
  std::vector<std::string> modes;
  std::optional<bool> rbf;
  std::vector<double> rbf_width;
  std::optional<bool> fading_memory;
  std::optional<bool> model_replay;
  uint32_t threads = 0;  // 0: unset
};

struct DreamProgress {
  uint64_t dream_id = 0;
  std::string phase;
  std::string message;
  uint64_t episodes = 0;
  uint64_t transitions = 0;
  uint64_t episodes_done = 0;
  uint64_t episodes_total = 0;
  uint32_t sweep = 0;
  double fraction = 0;
  uint64_t updates = 0;
  uint64_t planning_updates = 0;
  double max_change = 0;
  bool converged = false;
  double eta_s = 0;
  bool done = false;
  bool installed = false;
};

// --- Events, for the dashboards ---

struct StateChanged {
  uint64_t episode = 0;
  uint32_t step = 0;
  uint64_t previous = 0;
  uint64_t state = 0;
  bool transition = false;
  double td_error = 0;
};
struct ActionChosen {
  uint64_t command_id = 0;
  learning::ActionId action = learning::ActionId::kDoNothing;
  learning::ActionSource source = learning::ActionSource::kPolicy;
  std::vector<float> probabilities;
  uint64_t state = 0;
};
struct RewardGiven {
  uint64_t episode = 0;
  uint64_t state = 0;
  learning::RewardKind kind = learning::RewardKind::kNone;
  double value = 0;
  std::string cause;
};
struct ModeChanged {
  Mode mode = Mode::kIdle;
  Mode previous = Mode::kIdle;
};
struct EpisodeEnded {
  uint64_t episode = 0;
  uint32_t steps = 0;
  learning::Outcome outcome = learning::Outcome::kNone;
};
struct DreamingChanged {
  double fraction = 0;
  uint32_t sweep = 0;
  uint64_t updates = 0;
  double max_change = 0;
  double eta_s = 0;
  std::string phase;
  bool done = false;
  bool installed = false;
  uint64_t dream_id = 0;
};
struct FaultReported {
  std::string what;
  std::string message;
  uint64_t command_id = 0;
};
struct LinkChanged {
  bool linked = false;
  bool lost = false;
  std::string peer;
};
// A praise or scolding made a final entry two-sided.
struct AmbiguityFound {
  uint64_t episode = 0;
  RewardEntryInfo entry;
  std::string cause;  // "praise" or "scold"
  std::string message;
};
using BrainEvent = std::variant<SensorFrame, StateChanged, ActionChosen, RewardGiven,
                                ModeChanged, EpisodeEnded, DreamingChanged, FaultReported,
                                LinkChanged, AmbiguityFound>;

// Where the brain's events go (the EventHub). Called on the brain's strand.
class EventPublisher {
 public:
  virtual ~EventPublisher() = default;
  virtual void Publish(BrainEvent event) = 0;
};

}  // namespace aibo::server

#endif  // AIBO_SERVER_BRAIN_TYPES_H_
