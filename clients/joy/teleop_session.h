// TeleopSession: aibo-joy's Teleop.Drive stream to aibod. It takes the teleop
// lease, sends intents (a stop is Teleop's Stop: the robot abandons its action
// at once and a queued command is dropped, in every mode), keeps the lease with
// heartbeats while its owner calls KeepAlive(), and prints what aibod answers:
// the robot's state after each step, its last action and who chose it,
// rewards, each stop, refusals. When the lease is lost (aibod
// stopped, the lease expired, another client holds it) it says so - naming the
// holder - and tries again every retry_interval.
//
// Thread-safe: Send, KeepAlive and Close may be called from any thread; a
// background thread reads the stream.
#ifndef AIBO_CLIENTS_JOY_TELEOP_SESSION_H_
#define AIBO_CLIENTS_JOY_TELEOP_SESSION_H_

#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "clients/common/connection.h"
#include "clients/joy/joy_mapping.h"
#include "common/status.h"

namespace aibo::joy {

struct TeleopSessionOptions {
  // aibod's address, credentials and operator token ("" sends none).
  clients::Connection aibod;
  // Prints one line (no newline). Called from several threads, one call at a
  // time per session; must be safe alongside the caller's own printing.
  std::function<void(const std::string&)> print;
  std::chrono::milliseconds retry_interval{1000};
};

class TeleopSession {
 public:
  explicit TeleopSession(TeleopSessionOptions options);
  // Close(false) unless closed.
  ~TeleopSession();
  TeleopSession(const TeleopSession&) = delete;
  TeleopSession& operator=(const TeleopSession&) = delete;

  // Connects in the background, and again whenever the stream ends.
  void Start();

  // Sends the intent now. False, and prints why, when the lease is not held.
  // kQuit is not sent (the caller quits).
  bool Send(const Intent& intent);

  // A heartbeat when nothing went to aibod for a third of the lease timeout.
  // Call it from the input loop (so a stuck loop loses the lease and stops the
  // robot) at least every sixth of the lease timeout.
  void KeepAlive();

  // Whether aibod accepted this client and the lease is still held.
  bool holding() const;

  // Ok, or why aibod refuses this client for good (a bad or under-privileged
  // token); the session stops trying then.
  Status fatal() const;

  // Sends one stop first when `stop` and the lease is held (waiting up to 2 s
  // until aibod answers it, Stopped or refused), then ends the stream (waiting
  // up to 2 s for aibod to close it) and stops reconnecting. Idempotent.
  void Close(bool stop);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aibo::joy

#endif  // AIBO_CLIENTS_JOY_TELEOP_SESSION_H_
