#include "clients/dash/detail/http_handler.h"

#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "clients/dash/host_port.h"
#include "clients/dash/web_assets.h"

namespace aibo::dash::detail {
namespace {

namespace beast = boost::beast;
namespace websocket = beast::websocket;

constexpr size_t kBodyLimit = 64 * 1024;
constexpr char kModes[] = "idle, teach, online, combined or offline";

http::status HttpStatusFor(StatusCode code) {
  switch (code) {
    case StatusCode::kInvalidArgument:
    case StatusCode::kOutOfRange:
      return http::status::bad_request;
    case StatusCode::kUnauthenticated:
      return http::status::unauthorized;
    case StatusCode::kPermissionDenied:
      return http::status::forbidden;
    case StatusCode::kNotFound:
      return http::status::not_found;
    case StatusCode::kFailedPrecondition:
    case StatusCode::kAborted:
    case StatusCode::kAlreadyExists:
      return http::status::conflict;
    case StatusCode::kUnavailable:
    case StatusCode::kDeadlineExceeded:
      return http::status::service_unavailable;
    default:
      return http::status::internal_server_error;
  }
}

// Error messages quote at most this many bytes of what a client sent.
constexpr size_t kMaxQuotedBytes = 64;

std::string Quote(std::string_view sent) {
  if (sent.size() <= kMaxQuotedBytes) return std::string(sent);
  return std::string(sent.substr(0, kMaxQuotedBytes)) + "...";
}

// Messages quote what a client sent, which need not be UTF-8: invalid bytes
// become U+FFFD instead of an exception that would end the server's thread.
std::string ErrorJson(std::string_view message, std::string_view code = "") {
  nlohmann::json j = {{"error", std::string(message)}};
  if (!code.empty()) j["code"] = std::string(code);
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string_view View(beast::string_view s) { return {s.data(), s.size()}; }

// The host part of a Host header ("127.0.0.1:8080", "[::1]:80", "localhost").
std::string_view HostOf(std::string_view header) {
  if (!header.empty() && header.front() == '[') {
    const auto close = header.find(']');
    return close == std::string_view::npos ? header : header.substr(1, close - 1);
  }
  return header.substr(0, header.find(':'));
}

// A browser's Origin ("http://127.0.0.1:8080") names the Host it was sent to
// when the request comes from the dashboard's own page.
bool SameOrigin(std::string_view origin, std::string_view host) {
  for (std::string_view scheme : {"http://", "https://"}) {
    if (origin.substr(0, scheme.size()) == scheme) {
      origin.remove_prefix(scheme.size());
      return !host.empty() &&
             beast::iequals(beast::string_view(origin.data(), origin.size()),
                            beast::string_view(host.data(), host.size()));
    }
  }
  return false;
}

// A complete response: our headers, the body, keep-alive and its length.
Response Make(http::status status, std::string body, unsigned version, bool keep_alive,
              std::string_view allow = "") {
  Response r{status, version};
  r.set(http::field::server, "aibo-dash");
  r.set(http::field::content_type, "application/json");
  r.set(http::field::cache_control, "no-store");
  if (!allow.empty()) r.set(http::field::allow, std::string(allow));
  r.body() = std::move(body);
  r.keep_alive(keep_alive);
  r.prepare_payload();
  return r;
}

HttpAction Respond(Response response) {
  HttpAction a;
  a.response = std::move(response);
  return a;
}

}  // namespace

void LimitRequestParser(RequestParser* parser) { parser->body_limit(kBodyLimit); }

HttpAction HandleRequest(const Request& request, const HttpHandlerOptions& options) {
  const unsigned version = request.version();
  const bool keep_alive = request.keep_alive();
  const auto respond = [&](http::status status, std::string body,
                           std::string_view allow = "") {
    return Respond(Make(status, std::move(body), version, keep_alive, allow));
  };
  if (!options.allow_remote) {
    const std::string_view host = HostOf(View(request[http::field::host]));
    if (!IsLoopbackHost(host)) {
      return respond(http::status::forbidden,
                     ErrorJson("Host '" + Quote(host) +
                               "' is not a loopback name; this dashboard serves "
                               "127.0.0.1/localhost only (aibo-dash --allow-remote "
                               "serves others)"));
    }
  }
  // Another site's page may not drive the dashboard through the user's
  // browser: WebSockets and POSTs from pages of other origins are refused.
  const bool from_page =
      websocket::is_upgrade(request) || request.method() == http::verb::post;
  if (from_page && request.find(http::field::origin) != request.end() &&
      !SameOrigin(View(request[http::field::origin]), View(request[http::field::host]))) {
    return respond(http::status::forbidden,
                   ErrorJson("Origin '" + Quote(View(request[http::field::origin])) +
                             "' is not this dashboard's page"));
  }
  const std::string_view target = View(request.target());
  const std::string_view path = target.substr(0, target.find('?'));
  if (websocket::is_upgrade(request)) {
    if (path != "/ws") {
      return respond(http::status::not_found, ErrorJson("WebSocket is at /ws"));
    }
    HttpAction a;
    a.kind = HttpAction::Kind::kUpgrade;
    return a;
  }
  if (path == "/ws") {
    return respond(http::status::bad_request,
                   ErrorJson("/ws takes a WebSocket upgrade request"));
  }
  if (path == "/api/mode") {
    if (request.method() != http::verb::post) {
      return respond(http::status::method_not_allowed,
                     ErrorJson("/api/mode takes POST {\"mode\": ...}"), "POST");
    }
    nlohmann::json body;
    try {
      body = nlohmann::json::parse(request.body());
    } catch (const nlohmann::json::exception& e) {
      return respond(http::status::bad_request,
                     ErrorJson(std::string("body is not JSON (") + e.what() +
                               "); send {\"mode\": \"teach\"}"));
    }
    if (!body.is_object() || !body.contains("mode") || !body["mode"].is_string() ||
        body["mode"].get<std::string>().empty()) {
      return respond(
          http::status::bad_request,
          ErrorJson(std::string("body must be {\"mode\": NAME} with NAME one of ") +
                    kModes));
    }
    HttpAction a;
    a.kind = HttpAction::Kind::kSetMode;
    a.mode = body["mode"].get<std::string>();
    a.authorization = std::string(View(request[http::field::authorization]));
    return a;
  }
  if (request.method() != http::verb::get && request.method() != http::verb::head) {
    return respond(http::status::method_not_allowed,
                   ErrorJson(Quote(path) + " takes GET"), "GET, HEAD");
  }
  if (path == "/api/snapshot") return respond(http::status::ok, options.snapshot());
  if (const WebAsset* asset = FindWebAsset(path)) {
    Response r = Make(http::status::ok, std::string(asset->body), version, keep_alive);
    r.set(http::field::content_type, std::string(asset->content_type));
    // HEAD: the headers of the GET, Content-Length included, and no body.
    if (request.method() == http::verb::head) r.body().clear();
    return Respond(std::move(r));
  }
  return respond(http::status::not_found,
                 ErrorJson("no such page '" + Quote(path) +
                           "'; try /, /api/snapshot, /api/mode or /ws"));
}

Response ParseErrorResponse(const beast::error_code& ec, unsigned version) {
  return Make(ec == http::error::body_limit ? http::status::payload_too_large
                                            : http::status::bad_request,
              ErrorJson("bad request: " + ec.message()), version, /*keep_alive=*/false);
}

Response ModeResponse(const StatusOr<std::string>& reply, unsigned version,
                      bool keep_alive) {
  if (reply.ok()) return Make(http::status::ok, *reply, version, keep_alive);
  return Make(HttpStatusFor(reply.status().code()),
              ErrorJson(reply.status().message(), StatusCodeName(reply.status().code())),
              version, keep_alive);
}

HttpAction HandleRequestBytes(std::string_view bytes, const HttpHandlerOptions& options) {
  if (bytes.empty()) {
    HttpAction a;
    a.kind = HttpAction::Kind::kClose;
    return a;
  }
  RequestParser parser;
  LimitRequestParser(&parser);
  beast::error_code ec;
  // As http::read does: put what there is, then the end of the stream.
  while (!ec && !parser.is_done() && !bytes.empty()) {
    const size_t used = parser.put(boost::asio::buffer(bytes.data(), bytes.size()), ec);
    bytes.remove_prefix(used);
    if (ec == http::error::need_more) {
      if (bytes.empty()) break;
      ec = {};
      if (used == 0) break;  // a partial token the parser cannot take yet
    }
  }
  if (ec == http::error::need_more || (!ec && !parser.is_done())) {
    ec = {};
    parser.put_eof(ec);
  }
  if (ec) return Respond(ParseErrorResponse(ec, 11));
  return HandleRequest(parser.get(), options);
}

}  // namespace aibo::dash::detail
