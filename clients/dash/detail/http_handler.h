// The dashboard's answer to one HTTP request, apart from any socket: the
// routes, the loopback-Host and same-Origin checks and the JSON error bodies
// (dash_server.h lists them). DashServer's sessions do the I/O around it; the
// fuzzer (fuzz/dash_http_fuzzer.cc) feeds it bytes directly, so both run the
// same code.
//
// Pure apart from the snapshot callback; thread-safe when it is.
#ifndef AIBO_CLIENTS_DASH_DETAIL_HTTP_HANDLER_H_
#define AIBO_CLIENTS_DASH_DETAIL_HTTP_HANDLER_H_

#include <boost/beast/http.hpp>
#include <cstddef>
#include <functional>
#include <string>
#include <string_view>

#include "common/status.h"

namespace aibo::dash::detail {

namespace http = boost::beast::http;
using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;
using RequestParser = http::request_parser<http::string_body>;

struct HttpHandlerOptions {
  bool allow_remote = false;
  // GET /api/snapshot. Required; must not block.
  std::function<std::string()> snapshot;
};

// What the server does with a request.
struct HttpAction {
  enum class Kind {
    kRespond,  // send `response`
    kUpgrade,  // accept the request as the WebSocket at /ws
    kSetMode,  // ask aibod for `mode` with `authorization`, then ModeResponse()
    kClose,    // send nothing and close (the peer closed before a request)
  };
  Kind kind = Kind::kRespond;
  Response response;  // kRespond: complete, keep-alive and length set
  std::string mode;
  std::string authorization;  // the Authorization header, or ""
};

// Sets the limits every request is read under (a body over 64 kB is 413).
void LimitRequestParser(RequestParser* parser);

// Routes a request that parsed. Never fails: refusals are responses.
HttpAction HandleRequest(const Request& request, const HttpHandlerOptions& options);

// The response to bytes the parser refused: 413 past the body limit, else 400
// naming the parser's complaint. It closes the connection.
Response ParseErrorResponse(const boost::beast::error_code& ec, unsigned version);

// The response to a mode change aibod accepted (its JSON reply) or refused
// (the status mapped to an HTTP status, with its code name).
Response ModeResponse(const StatusOr<std::string>& reply, unsigned version,
                      bool keep_alive);

// Parses `bytes` as what a client sent before closing its side, under
// LimitRequestParser's limits, and handles the first request in them as the
// server does: kClose for no bytes, ParseErrorResponse for bytes that are not
// a complete request, HandleRequest otherwise.
HttpAction HandleRequestBytes(std::string_view bytes, const HttpHandlerOptions& options);

}  // namespace aibo::dash::detail

#endif  // AIBO_CLIENTS_DASH_DETAIL_HTTP_HANDLER_H_
