// RobotClient: the bridge's R-CODE client for one robot (a real AIBO or
// aibo-sim) over TCP, as RCODE.md describes the protocol.
//
// Synchronous: every call blocks until its reply or a deadline, running the
// client's own private io_context on the calling thread. Boost stays out of
// this header.
//
// Protocol handling:
//  - Connect() waits for the banner ending in "<READY>" and the ACK byte. It
//    keeps the first max_banner_lines lines and only counts the rest, so a
//    robot that talks without end before "<READY>" costs no memory (lines are
//    cut at the reader's 200 bytes, as the robot cuts its own).
//  - Control bytes (ACK/SYN/NAK) are stripped wherever they fall (LineReader);
//    SYN and NAK are queued as events, ACK is dropped.
//  - Every sent line is echoed; the client skips lines up to the echo of its
//    own line, then takes the reply: GET -> one value line, PRINT -> one line of
//    up to five integers. Statements with no reply (PLAY, SET, STOP, ...) are
//    followed by a comment line as a fence, so an ERROR line they cause is
//    attributed to them.
//  - Lines that belong to no request ("Stopped.", trace output, garbage) are
//    queued as events (see TakeEvents()), as are ERROR lines seen outside a
//    request. An ERROR reply to a request is returned as INVALID_ARGUMENT and
//    the connection stays up.
//  - Transport failures close the connection and return UNAVAILABLE: refused
//    or timed-out connect, no bytes for silence_timeout, no complete reply
//    within reply_timeout, the robot closing (also mid-line). Later calls
//    return UNAVAILABLE until Connect() succeeds again.
//
// Thread-safety: not thread-safe. One thread owns a RobotClient; distinct
// clients are independent.
#ifndef AIBO_RCODE_BRIDGE_ROBOT_CLIENT_H_
#define AIBO_RCODE_BRIDGE_ROBOT_CLIENT_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace aibo::rcode {

struct RobotClientOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 21002;
  // Resolving and establishing the TCP connection.
  std::chrono::milliseconds connect_timeout{3000};
  // From connect to "<READY>" + ACK.
  std::chrono::milliseconds banner_timeout{5000};
  // Banner lines kept for banner(); later ones are counted, not kept.
  size_t max_banner_lines = 16;
  // No byte at all for this long while a reply is awaited: the robot is gone.
  std::chrono::milliseconds silence_timeout{2000};
  // From sending a request to its complete reply (bounds a robot that keeps
  // talking without answering).
  std::chrono::milliseconds reply_timeout{5000};
  // Between GET:Wait polls in WaitIdle().
  std::chrono::milliseconds wait_poll_interval{50};
  // Events kept for TakeEvents(); older ones are dropped (and counted).
  size_t max_queued_events = 256;
};

// Something the robot sent that answered no request.
struct RobotEvent {
  enum class Kind {
    kLine,       // an unrelated line, e.g. "Stopped." or trace output
    kError,      // an ERROR line outside any request
    kSyn,        // a program reached SYNC
    kNak,        // the NAK byte
    kMalformed,  // an overlong or binary line; text is escaped for logs
  };
  Kind kind = Kind::kLine;
  std::string text;

  friend bool operator==(const RobotEvent&, const RobotEvent&) = default;
};

class RobotClient {
 public:
  explicit RobotClient(RobotClientOptions options);
  ~RobotClient();  // closes the connection (without @DISS)

  RobotClient(const RobotClient&) = delete;
  RobotClient& operator=(const RobotClient&) = delete;

  // Connects and waits for the banner. Closes any previous connection first.
  // Errors: UNAVAILABLE (refused, unresolvable, timed out, closed or silent
  // before "<READY>"+ACK; the message counts the banner lines seen and quotes
  // at most 64 bytes of the last).
  Status Connect();

  // Sends "@DISS" (best effort) and closes. Idempotent.
  void Disconnect();

  bool connected() const;

  // The first max_banner_lines banner lines of the current connection,
  // "<READY>" excluded.
  const std::vector<std::string>& banner() const;

  // Sends one statement that prints nothing when it succeeds (PLAY, SET, CLR,
  // STOP, ...) and waits until the robot has taken it.
  // Errors: INVALID_ARGUMENT for a statement BuildCommandLine rejects or when
  // the robot answers with an ERROR line (message included; still connected);
  // UNAVAILABLE as above.
  Status Send(std::string_view statement);

  // GET:<var>. Errors: INVALID_ARGUMENT for an ERROR reply (e.g. an unknown
  // variable) or a value that does not fit an int; UNAVAILABLE as above.
  StatusOr<int> Get(std::string_view var);

  // Reads the variables in order, five per PRINT line, all PRINT lines sent in
  // one write (one round trip). Errors: INVALID_ARGUMENT for an empty list, a
  // name that does not fit a PRINT line, or an ERROR reply; UNAVAILABLE.
  StatusOr<std::vector<int>> ReadSensors(std::span<const std::string> names);

  // Polls GET:Wait until it is 0. Errors: DEADLINE_EXCEEDED when it is not 0
  // within timeout (still connected); as Get().
  Status WaitIdle(std::chrono::milliseconds timeout);

  // Returns and clears the queued unrelated events, oldest first.
  std::vector<RobotEvent> TakeEvents();
  // Events dropped because the queue was full, since construction.
  uint64_t dropped_events() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aibo::rcode

#endif  // AIBO_RCODE_BRIDGE_ROBOT_CLIENT_H_
