// DashServer: the dashboard's HTTP and WebSocket server (Boost.Beast), on its
// own thread.
//
//   GET  /, /dash.js, ...   the page, built into the binary (web_assets.h)
//   GET  /api/snapshot      everything the dashboard knows now (JSON)
//   POST /api/mode          {"mode": "teach"}; the request's Authorization
//                           header is passed on to aibod, which decides
//   GET  /ws                WebSocket: a {"type":"snapshot"} message, then
//                           every published message, through a bounded queue
//                           of its own ({"type":"dropped"} says how many a
//                           slow client lost)
//
// Every peer is bounded: a WebSocket message from a page larger than
// max_message_bytes closes that connection (1009, "message too big") before
// it is buffered; a page that takes no message for send_timeout (it stopped
// reading) is dropped; a connection that sends no whole request (HTTP) or
// answers no ping (WebSocket) within idle_timeout is closed; past
// max_connections a new connection is answered 503 and closed. When the
// process runs out of descriptors the accept loop turns connections away with
// 503 (through a spare descriptor, common/spare_descriptor.h) and serves
// again as soon as descriptors free.
//
// Errors are JSON {"error": "..."} with a status that fits: 400 for a body
// that is not what the route takes, 401/403 for a missing or weak token, 404,
// 405, 409 for a mode change aibod refused, 503 when aibod is unreachable.
// Unless allow_remote, only loopback addresses may be listened on and only
// loopback Host headers are answered (a page elsewhere cannot rebind a name
// onto this port). WebSocket upgrades and POSTs that carry an Origin must
// come from the dashboard's own page (same scheme-less host:port as Host).
//
// Start and Stop from one thread; the callbacks run on the server's threads.
// REQUIRES: every limit >= 1.
#ifndef AIBO_CLIENTS_DASH_DASH_SERVER_H_
#define AIBO_CLIENTS_DASH_DASH_SERVER_H_

#include <chrono>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "clients/dash/fan_out.h"
#include "clients/dash/host_port.h"
#include "common/status.h"

namespace aibo::dash {

struct DashServerOptions {
  std::string listen = "127.0.0.1:8080";  // host:port; port 0 picks one
  bool allow_remote = false;
  FanOut* fan_out = nullptr;  // not owned; must outlive the server. Required.
  // GET /api/snapshot and the first WebSocket message. Required; must not block.
  std::function<std::string()> snapshot;
  // POST /api/mode: (mode, Authorization header or "") -> aibod's reply as
  // JSON. May block (it runs off the network thread). Required.
  std::function<StatusOr<std::string>(const std::string& mode,
                                      const std::string& authorization)>
      set_mode;
  size_t client_queue = 256;             // messages queued per WebSocket client
  size_t max_message_bytes = 64 * 1024;  // largest WebSocket message a page may send
  size_t max_connections = 128;          // open HTTP and WebSocket connections
  std::chrono::milliseconds idle_timeout{60000};
  std::chrono::milliseconds send_timeout{30000};
};

class DashServer {
 public:
  explicit DashServer(DashServerOptions options);
  ~DashServer();  // Stop()s
  DashServer(const DashServer&) = delete;
  DashServer& operator=(const DashServer&) = delete;

  // Binds and starts serving; returns the bound port. INVALID_ARGUMENT for a
  // malformed address or a non-loopback one without allow_remote (the message
  // says so), UNAVAILABLE when the port cannot be bound.
  StatusOr<int> Start();
  // Closes every connection and joins the threads. Idempotent.
  void Stop();

  // Connections open now, and those turned away so far (over max_connections
  // or out of descriptors). Any thread.
  size_t connections() const;
  uint64_t turned_away() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aibo::dash

#endif  // AIBO_CLIENTS_DASH_DASH_SERVER_H_
