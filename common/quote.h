// Quoting what a peer sent in an error message or a log line.
//
// Every process that answers strangers (aibod, rcode-bridge, aibo-sim, the
// dashboard) quotes their bytes through these, so a 100 kB value comes back
// as 64 escaped bytes and "...", never whole: a whole echo can exceed the
// peer's metadata limit (gRPC answers RESOURCE_EXHAUSTED instead of the real
// error) or flood the log. Pure functions; thread-safe.
#ifndef AIBO_COMMON_QUOTE_H_
#define AIBO_COMMON_QUOTE_H_

#include <cstddef>
#include <string>
#include <string_view>

namespace aibo {

// Error messages quote at most this many bytes of what a peer sent.
inline constexpr size_t kMaxQuotedBytes = 64;

// Makes bytes printable for logs: control and non-ASCII bytes become \xNN.
std::string EscapeForLog(std::string_view bytes);

// What an error message may quote of bytes a peer sent: the first
// kMaxQuotedBytes, escaped as EscapeForLog does, and "..." when more was cut.
std::string QuoteForError(std::string_view bytes);

}  // namespace aibo

#endif  // AIBO_COMMON_QUOTE_H_
