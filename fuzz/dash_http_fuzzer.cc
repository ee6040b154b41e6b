// aibo-dash's HTTP request handling (clients/dash/detail/http_handler.h), the
// function its sessions call, fed the bytes a client sends: every input gets
// an action, a refusal is a complete JSON error, and what the client sent is
// quoted only in part.
#include <cstddef>
#include <cstdint>
#include <string>

#include "clients/dash/detail/http_handler.h"
#include "fuzz/fuzz_check.h"

using aibo::fuzz::Check;
namespace detail = aibo::dash::detail;
namespace http = detail::http;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const detail::HttpHandlerOptions options{
      .allow_remote = false,
      .snapshot = [] { return std::string("{\"mode\":\"idle\"}"); }};
  // The first byte's low bit also tries the remote-allowed dashboard.
  detail::HttpHandlerOptions remote = options;
  remote.allow_remote = size > 0 && (data[0] & 1);
  const detail::HttpAction a =
      detail::HandleRequestBytes(aibo::fuzz::AsText(data, size), remote);
  if (a.kind != detail::HttpAction::Kind::kRespond) return 0;
  const detail::Response& r = a.response;
  Check(r.has_content_length(), "a response without its length");
  if (r.result_int() >= 400) {
    Check(r[http::field::content_type] == "application/json",
          "an error that is not JSON");
    Check(r.body().starts_with("{\"error\":"), "an error body without \"error\"");
    // Quotes are cut at 64 bytes, each byte at most a 6-byte JSON escape.
    Check(r.body().size() <= 1024, "an error quotes too much of the request");
  }
  return 0;
}
