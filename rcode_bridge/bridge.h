// Bridge: the robot's side of aibod. Reads the robot's sensors over R-CODE
// (RobotClient) and streams them to aibod's RobotLink as SensorFrames; runs
// aibod's ActionCommands through the ActionMap and reports each as finished;
// turns latched touch and voice flags into praise and scolding events.
//
// One loop, on the thread that calls Run():
//   - while idle, one frame every 1/frame_rate seconds, and one right after
//     each action completes (so aibod sees the action's result at once);
//   - an ActionCommand: its statement (PLAY...), then GET:Wait polls until 0 or
//     the timeout (the command's, capped by action_timeout), then ActionFinished
//     with the command id; a Stop during it sends STOP and finishes it !ok;
//   - robot faults (refused, dropped, silent): RobotLost at once, reconnects
//     with Backoff, RobotBack after the banner;
//   - aibod faults (refused, restarted, dropped): reconnects with Backoff, and
//     repeats RobotLost on the new link if the robot is still gone.
// The robot's R-CODE has no clock variable, so robot_time_ms is the bridge's
// monotonic clock at the read, in ms since the bridge started.
//
// Thread-safety: Run() on one thread; Shutdown() from any thread (or a signal
// watcher).
#ifndef AIBO_RCODE_BRIDGE_BRIDGE_H_
#define AIBO_RCODE_BRIDGE_BRIDGE_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "aibo/v1/robot_link.pb.h"
#include "clients/common/connection.h"
#include "common/status.h"
#include "rcode_bridge/action_map.h"
#include "rcode_bridge/backoff.h"
#include "rcode_bridge/robot_client.h"

namespace aibo::rcode {

// The variables a frame carries by default (the touch sensors of the map are
// added after them).
std::vector<std::string> DefaultFrameSensors();

struct BridgeOptions {
  RobotClientOptions robot;
  // aibod's address, credentials and token (clients/common/connection.h).
  clients::Connection aibod;
  // Frame variables; empty: DefaultFrameSensors(). The map's touch sensors and
  // AU_Voice / AU_Voice_ID are always read too.
  std::vector<std::string> sensors;
  double frame_rate = 10.0;  // idle frames per second, > 0
  // Upper bound for one action (aibod's timeout_ms is used when shorter).
  std::chrono::milliseconds action_timeout{10000};
  BackoffOptions robot_backoff{.initial_delay = std::chrono::milliseconds(100),
                               .max_delay = std::chrono::milliseconds(5000)};
  BackoffOptions aibod_backoff{.initial_delay = std::chrono::milliseconds(100),
                               .max_delay = std::chrono::milliseconds(5000)};
  // No robot: every statement is written to dry_run_out instead, reads answer 0.
  bool dry_run = false;
  std::ostream* dry_run_out = nullptr;  // required with dry_run; not owned
};

// The frame message for values read in the order of names.
// REQUIRES: names.size() == values.size().
aibo::v1::BridgeMessage BuildFrame(const std::vector<std::string>& names,
                                   const std::vector<int>& values, int64_t robot_time_ms,
                                   uint64_t seq);

// The praise/scold events the map makes of one read: a latched touch sensor
// read as 1 (SENSOR_HEAD for praise, SENSOR_BACK for scolding), AU_Voice read
// as 1 with an AU_Voice_ID the map knows. Other reads make no event.
std::vector<aibo::v1::BridgeMessage> BuildFeedback(const ActionMap& map,
                                                   const std::vector<std::string>& names,
                                                   const std::vector<int>& values,
                                                   int64_t robot_time_ms);

// Counters, for tests and logs.
struct BridgeStats {
  uint64_t frames_sent = 0;
  uint64_t actions_done = 0;
  uint64_t actions_failed = 0;
  uint64_t robot_lost = 0;
  uint64_t robot_back = 0;
  uint64_t aibod_links = 0;  // streams opened to aibod
};

class Bridge {
 public:
  // INVALID_ARGUMENT for frame_rate <= 0, bad backoff options, dry_run without
  // dry_run_out, or a sensor name that does not fit a PRINT line.
  static StatusOr<std::unique_ptr<Bridge>> Create(BridgeOptions options, ActionMap map);
  ~Bridge();

  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;

  // Runs until Shutdown(); returns OK then. Faults of the robot or of aibod
  // are retried, never returned.
  Status Run();
  // Makes Run() return soon (within one robot reply). Idempotent.
  void Shutdown();

  BridgeStats stats() const;
  // What a frame reads, in order.
  const std::vector<std::string>& read_names() const;

 private:
  class Impl;
  explicit Bridge(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace aibo::rcode

#endif  // AIBO_RCODE_BRIDGE_BRIDGE_H_
