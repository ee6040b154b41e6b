#include "rcode_bridge/rcode_reader.h"

#include <charconv>

namespace aibo::rcode {

namespace {

constexpr std::string_view kErrorPrefix = "ERROR:";

bool IsBinary(unsigned char c) { return (c < 0x20 && c != '\t') || c == 0x7f; }

std::string_view TrimBlanks(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

std::string_view ReaderEvent::ErrorMessage() const {
  if (kind != EventKind::kError) return {};
  return TrimBlanks(std::string_view(text).substr(kErrorPrefix.size()));
}

bool IsControlByte(char c) {
  const auto b = static_cast<uint8_t>(c);
  return b == static_cast<uint8_t>(ControlByte::kAck) ||
         b == static_cast<uint8_t>(ControlByte::kNak) ||
         b == static_cast<uint8_t>(ControlByte::kSyn);
}

LineReader::LineReader(ReaderOptions options) : options_(options) {}

void LineReader::Feed(std::string_view bytes, std::vector<ReaderEvent>* out) {
  for (const char c : bytes) {
    if (IsControlByte(c)) {
      // Stripped before lines are split: a CR, ACK, LF sequence is still CRLF.
      out->push_back(ReaderEvent{EventKind::kControl, {}, static_cast<ControlByte>(c)});
      continue;
    }
    if (c == '\n' && after_cr_) {
      after_cr_ = false;
      continue;
    }
    after_cr_ = false;
    if (c == '\r' || c == '\n') {
      EndLine(out);
      after_cr_ = (c == '\r');
      continue;
    }
    if (discarding_) continue;
    if (line_.size() == options_.max_line_bytes) {
      out->push_back(ReaderEvent{EventKind::kOverlong, std::move(line_)});
      line_.clear();
      binary_ = false;
      discarding_ = true;
      continue;
    }
    if (IsBinary(static_cast<unsigned char>(c))) binary_ = true;
    line_.push_back(c);
  }
}

void LineReader::EndLine(std::vector<ReaderEvent>* out) {
  if (discarding_) {
    discarding_ = false;
    return;
  }
  EventKind kind = EventKind::kLine;
  if (binary_) {
    kind = EventKind::kBinary;
  } else if (std::string_view(line_).starts_with(kErrorPrefix)) {
    kind = EventKind::kError;
  }
  out->push_back(ReaderEvent{kind, std::move(line_)});
  line_.clear();
  binary_ = false;
}

void LineReader::Close(std::vector<ReaderEvent>* out) {
  if (!discarding_ && !line_.empty()) {
    out->push_back(ReaderEvent{EventKind::kTruncated, std::move(line_)});
  }
  line_.clear();
  binary_ = false;
  discarding_ = false;
  after_cr_ = false;
}

StatusOr<std::string> BuildCommandLine(std::string_view statement) {
  for (const char c : statement) {
    if (c == '\r' || c == '\n' || IsControlByte(c)) {
      return InvalidArgumentError(
          "R-CODE statement holds a line break or control byte: " +
          EscapeForLog(statement));
    }
  }
  if (statement.size() + 1 > kClientMaxLineBytes) {
    return OutOfRangeError("R-CODE line of " + std::to_string(statement.size() + 1) +
                           " bytes exceeds the robot's limit of " +
                           std::to_string(kClientMaxLineBytes) + ": " +
                           std::string(statement.substr(0, 40)) + "...");
  }
  std::string line(statement);
  line.push_back('\n');
  return line;
}

StatusOr<std::string> BuildPlayActionLine(std::string_view name,
                                          std::span<const std::string> args) {
  std::string statement = "PLAY:ACTION:";
  statement += name;
  for (const std::string& arg : args) {
    statement += ':';
    statement += arg;
  }
  return BuildCommandLine(statement);
}

StatusOr<std::string> BuildPrintLine(std::string_view format,
                                     std::span<const std::string> values) {
  if (values.size() > 5) {
    return InvalidArgumentError("PRINT takes at most five values, got " +
                                std::to_string(values.size()));
  }
  if (format.find('"') != std::string_view::npos) {
    return InvalidArgumentError("PRINT format may not hold a double quote");
  }
  std::string statement = "PRINT:\"";
  statement += format;
  statement += '"';
  for (const std::string& v : values) {
    statement += ':';
    statement += v;
  }
  return BuildCommandLine(statement);
}

StatusOr<long> ParseGetValue(std::string_view line) {
  std::string_view s = TrimBlanks(line);
  if (s.starts_with("<GET>")) s = TrimBlanks(s.substr(5));
  long value = 0;
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, value);
  if (s.empty() || ec != std::errc() || ptr != end) {
    return InvalidArgumentError("not a GET value line: " + QuoteForError(line));
  }
  return value;
}

StatusOr<std::vector<int>> ParsePrintValues(std::string_view line, size_t count) {
  std::vector<int> values;
  size_t pos = 0;
  while (pos < line.size()) {
    while (pos < line.size() && (line[pos] == ' ' || line[pos] == '\t')) ++pos;
    if (pos == line.size()) break;
    size_t end = pos;
    while (end < line.size() && line[end] != ' ' && line[end] != '\t') ++end;
    int v = 0;
    const char* last = line.data() + end;
    const auto [ptr, ec] = std::from_chars(line.data() + pos, last, v);
    if (ec != std::errc() || ptr != last) {
      return InvalidArgumentError("not a PRINT value line (value " +
                                  std::to_string(values.size() + 1) +
                                  " is not an int): " + QuoteForError(line));
    }
    values.push_back(v);
    pos = end;
  }
  if (values.size() != count) {
    return InvalidArgumentError("not a PRINT value line (" +
                                std::to_string(values.size()) + " values, not " +
                                std::to_string(count) + "): " + QuoteForError(line));
  }
  return values;
}

}  // namespace aibo::rcode
