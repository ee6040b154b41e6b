// R-CODE framing: an incremental reader for the byte stream a robot (or
// aibo-sim) sends, and builders for the lines a client sends (see RCODE.md).
//
// The reader takes bytes in whatever chunks the socket delivers and turns them
// into events: complete lines, the single control bytes ACK/SYN/NAK (which may
// arrive anywhere, even inside a line, and are stripped before lines are split),
// and framing errors (overlong lines, binary garbage, a line cut by a close).
// Results do not depend on how the stream is chunked.
//
// Thread-safety: a LineReader is not thread-safe; one owner feeds it. The free
// functions are pure and safe from any thread.
#ifndef AIBO_RCODE_BRIDGE_RCODE_READER_H_
#define AIBO_RCODE_BRIDGE_RCODE_READER_H_

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/quote.h"
#include "common/status.h"

namespace aibo::rcode {

// The single bytes R-CODE sends without a newline.
enum class ControlByte : uint8_t {
  kAck = 0x06,  // after the banner, END, break commands and "Stopped."
  kNak = 0x15,
  kSyn = 0x16,  // a program reached SYNC
};

// Output lines of the robot are cut at 200 bytes.
inline constexpr size_t kRobotMaxLineBytes = 200;
// A client line is at most 127 bytes including its newline.
inline constexpr size_t kClientMaxLineBytes = 127;

enum class EventKind {
  kLine,       // an ordinary line; text is the line without its ending
  kError,      // a line starting "ERROR:"; text is the whole line
  kControl,    // a control byte; control says which
  kOverlong,   // a line longer than the limit; text holds its first max bytes,
               // the rest up to the next line ending is discarded
  kBinary,     // a line holding control characters other than TAB; text is raw
  kTruncated,  // the stream closed in the middle of a line; text is the part seen
};

struct ReaderEvent {
  EventKind kind = EventKind::kLine;
  std::string text;
  ControlByte control = ControlByte::kAck;  // meaningful for kControl only

  // For kError: the message after "ERROR:" with surrounding blanks removed.
  std::string_view ErrorMessage() const;

  friend bool operator==(const ReaderEvent&, const ReaderEvent&) = default;
};

struct ReaderOptions {
  // Longest line content accepted, not counting the line ending. Longer lines
  // are reported once as kOverlong.
  size_t max_line_bytes = kRobotMaxLineBytes;
};

// Splits a byte stream into R-CODE events. A line ends at CR, LF or CRLF (a CR
// followed by LF counts once, even when a chunk boundary or a control byte falls
// between them).
class LineReader {
 public:
  explicit LineReader(ReaderOptions options = {});

  // Consumes bytes and appends the events they complete to *out, in stream
  // order. Never fails: malformed input becomes error events.
  void Feed(std::string_view bytes, std::vector<ReaderEvent>* out);

  // Tells the reader the stream has ended. A partial line becomes one
  // kTruncated event. The reader is then empty and may be fed a new stream.
  void Close(std::vector<ReaderEvent>* out);

  // True when bytes of an unfinished line are held.
  bool HasPartialLine() const { return !line_.empty() || discarding_; }

 private:
  void EndLine(std::vector<ReaderEvent>* out);

  const ReaderOptions options_;
  std::string line_;
  bool binary_ = false;      // the current line holds a control character
  bool discarding_ = false;  // the current line was reported overlong
  bool after_cr_ = false;    // the last line ended in CR; a next LF is its tail
};

// True for the bytes a reader strips as control bytes.
bool IsControlByte(char c);

// Returns the statement as a client→robot line ending in LF.
// Errors: INVALID_ARGUMENT when the statement holds CR, LF or a control byte;
// OUT_OF_RANGE when the line with its newline exceeds kClientMaxLineBytes.
StatusOr<std::string> BuildCommandLine(std::string_view statement);

// "PLAY:ACTION:<name>[:<arg>...]" as a line; errors as BuildCommandLine.
StatusOr<std::string> BuildPlayActionLine(std::string_view name,
                                          std::span<const std::string> args = {});

// `PRINT:"<format>":v1:...` as a line. Errors: INVALID_ARGUMENT for more than
// five values or a format holding a double quote; otherwise as BuildCommandLine.
StatusOr<std::string> BuildPrintLine(std::string_view format,
                                     std::span<const std::string> values);

// Parses the value line of a GET reply: "312", or "<GET> 312" when the robot's
// Debug variable is set. Errors: INVALID_ARGUMENT when it is neither.
StatusOr<long> ParseGetValue(std::string_view line);

// Parses the value line of a PRINT reply of `count` "%d" values: exactly
// `count` decimal integers, each fitting an int, separated by blanks (spaces
// or tabs). Errors: INVALID_ARGUMENT quoting at most kMaxQuotedBytes of the
// line when it is anything else.
StatusOr<std::vector<int>> ParsePrintValues(std::string_view line, size_t count);

// EscapeForLog, QuoteForError and kMaxQuotedBytes are the project's one way
// of quoting a peer (common/quote.h); named here for the R-CODE code using them.
using ::aibo::EscapeForLog;
using ::aibo::kMaxQuotedBytes;
using ::aibo::QuoteForError;

}  // namespace aibo::rcode

#endif  // AIBO_RCODE_BRIDGE_RCODE_READER_H_
