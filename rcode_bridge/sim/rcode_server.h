// RcodeServer: serves the robot side of R-CODE over TCP, as an ERS-210 with
// R-CODE does on port 21002, for one client at a time.
//
// On connect the client gets the banner, "<READY>" and ACK; then every line is
// echoed and answered by an RcodeInterpreter over the shared SimControl. A
// second client meanwhile gets one ERROR line and is closed. Lines longer than
// 127 bytes (with the newline) are answered with an ERROR line.
//
// A client costs bounded memory whatever it sends: while its unread replies
// exceed max_unsent_reply_bytes the server stops reading from it (TCP then
// holds the client's writes back; nothing is lost), and a client that sends
// no line for idle_timeout, or leaves its replies unread that long, is closed
// and logged, so the one R-CODE slot is free for the next.
//
// Binds loopback only (127.0.0.1): the simulator has no authentication.
//
// Thread-safety: Start() spawns one I/O thread that runs every connection;
// port() and Stop() may be called from any thread.
#ifndef AIBO_RCODE_BRIDGE_SIM_RCODE_SERVER_H_
#define AIBO_RCODE_BRIDGE_SIM_RCODE_SERVER_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "common/status.h"
#include "rcode_bridge/sim/rcode_interpreter.h"
#include "rcode_bridge/sim/sim_control.h"

namespace aibo::sim {

inline constexpr uint16_t kDefaultRcodePort = 21002;

struct RcodeServerOptions {
  std::string bind_address = "127.0.0.1";
  uint16_t port = kDefaultRcodePort;  // 0 = an ephemeral port; see port()
  // Replies held for a client that has not read them; past this its lines
  // are not read until the replies drain below it. At least 1.
  size_t max_unsent_reply_bytes = 256 * 1024;
  // No complete line (or no reply read) for this long closes the client; an
  // idle one is told so in an ERROR line first. Zero: never.
  std::chrono::milliseconds idle_timeout{std::chrono::seconds(60)};
  InterpreterOptions interpreter;
};

class RcodeServer {
 public:
  // Binds, listens and starts serving on a thread of its own.
  // Errors: INVALID_ARGUMENT for any bind address but 127.0.0.1 (or
  // "localhost") or a zero max_unsent_reply_bytes; UNAVAILABLE when the port
  // cannot be bound.
  // REQUIRES: control outlives the server.
  static StatusOr<std::unique_ptr<RcodeServer>> Start(SimControl* control,
                                                      RcodeServerOptions options);

  // Stops the server (see Stop()).
  ~RcodeServer();

  RcodeServer(const RcodeServer&) = delete;
  RcodeServer& operator=(const RcodeServer&) = delete;

  // The bound port (the ephemeral one when options.port was 0).
  uint16_t port() const;

  // Closes the listening socket and every connection and joins the I/O
  // thread. Idempotent.
  void Stop();

 private:
  class Impl;
  explicit RcodeServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace aibo::sim

#endif  // AIBO_RCODE_BRIDGE_SIM_RCODE_SERVER_H_
