// AibodLink: the dashboard's side of aibod (and of aibo-sim, when one is
// attached). It keeps one Events.Subscribe stream open - reconnecting with
// backoff when aibod goes away - and writes what it learns into the DashModel,
// which publishes it to every open page:
//
//   "event"     every Event as it arrives (sensor frames included)
//   "link"      whether aibod is reachable, the last error, the next retry
//   "status"    Control.GetStatus, polled (mode, counts, robot link)
//   "params"    Control.GetParams, after each (re)connect and mode change
//   "policy"    Policy.Query for the current state after every ActionChosen
//               and StateChanged: Q-values, probabilities, greedy, explanation
//   "policy_status"  whether "policy" is for the robot's state now, or why not
//   "episodes"  Policy.ListEpisodes (the newest ones) after each EpisodeEnded
//   "yard"      SimWorld.GetGroundTruth, polled, with the yard's size
//   lists "rewards" and "faults": the most recent RewardGiven / Fault events
//
// Every message is the protobuf's JSON form (field names as in the .proto).
//
// Thread-safe. Start once; Stop (or the destructor) joins its threads.
#ifndef AIBO_CLIENTS_DASH_AIBOD_LINK_H_
#define AIBO_CLIENTS_DASH_AIBOD_LINK_H_

#include <chrono>
#include <memory>
#include <string>

#include "clients/common/connection.h"
#include "clients/dash/dash_model.h"
#include "common/status.h"

namespace aibo::dash {

struct AibodLinkOptions {
  // aibod's address and credentials; its token (a viewer token is enough)
  // is sent with every read.
  clients::Connection aibod;
  // aibo-sim's SimWorld address; empty: no simulator, no yard.
  std::string sim_address;
  double yard_width_m = 1.5;  // as aibo-sim's --yard-width / --yard-depth
  double yard_depth_m = 1.5;
  DashModel* model = nullptr;  // not owned; required
  std::chrono::milliseconds status_interval{500};
  std::chrono::milliseconds sim_interval{250};
  std::chrono::milliseconds backoff_initial{250};
  std::chrono::milliseconds backoff_max{5000};
  size_t episodes_kept = 500;  // newest episodes sent for the learning curve
};

class AibodLink {
 public:
  explicit AibodLink(AibodLinkOptions options);
  ~AibodLink();
  AibodLink(const AibodLink&) = delete;
  AibodLink& operator=(const AibodLink&) = delete;

  // Starts the threads; returns at once (aibod need not be up yet).
  void Start();
  void Stop();

  // Control.SetMode with the caller's own Authorization value ("Bearer ...";
  // empty: none - the dashboard's own token is never used to write). Returns
  // aibod's ModeReply as JSON, or aibod's error (UNAUTHENTICATED,
  // PERMISSION_DENIED, INVALID_ARGUMENT, FAILED_PRECONDITION, UNAVAILABLE).
  StatusOr<std::string> SetMode(const std::string& mode,
                                const std::string& authorization);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aibo::dash

#endif  // AIBO_CLIENTS_DASH_AIBOD_LINK_H_
