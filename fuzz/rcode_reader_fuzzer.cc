// The R-CODE reader (rcode_bridge/rcode_reader.h) over any byte stream, cut
// into chunks chosen by the input: its events must not depend on the cut
// (the header promises it), lines never exceed the limit, and the quoting
// helpers stay within their bounds.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz/fuzz_check.h"
#include "rcode_bridge/rcode_reader.h"

using aibo::fuzz::Check;
namespace rcode = aibo::rcode;

namespace {

std::vector<rcode::ReaderEvent> ReadAll(std::string_view stream, size_t max_line,
                                        std::string_view cuts) {
  rcode::LineReader reader(rcode::ReaderOptions{max_line});
  std::vector<rcode::ReaderEvent> events;
  size_t c = 0;
  while (!stream.empty()) {
    // Chunk sizes 1..16 from the cut bytes in turn; the whole rest without them.
    const size_t n = cuts.empty()
                         ? stream.size()
                         : 1 + static_cast<unsigned char>(cuts[c++ % cuts.size()]) % 16;
    const size_t take = n < stream.size() ? n : stream.size();
    reader.Feed(stream.substr(0, take), &events);
    stream.remove_prefix(take);
  }
  reader.Close(&events);
  Check(!reader.HasPartialLine(), "a closed reader holds no partial line");
  return events;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  // First byte: the line limit; then up to 8 cut bytes; the rest is the stream.
  const size_t max_line = 1 + data[0] % rcode::kRobotMaxLineBytes;
  const size_t ncuts = data[1] % 9;
  if (size < 2 + ncuts) return 0;
  const std::string_view cuts = aibo::fuzz::AsText(data + 2, ncuts);
  const std::string_view stream = aibo::fuzz::AsText(data + 2 + ncuts, size - 2 - ncuts);

  const std::vector<rcode::ReaderEvent> whole = ReadAll(stream, max_line, "");
  const std::vector<rcode::ReaderEvent> chunked = ReadAll(stream, max_line, cuts);
  Check(whole == chunked, "events depend on how the stream is chunked");

  for (const rcode::ReaderEvent& e : whole) {
    if (e.kind == rcode::EventKind::kControl) continue;
    Check(e.text.size() <= max_line, "an event's text exceeds the line limit");
    Check(e.text.find_first_of("\r\n") == std::string::npos,
          "a line holds a line ending");
    for (const char c : e.text)
      Check(!rcode::IsControlByte(c), "a control byte in a line");
    if (e.kind == rcode::EventKind::kError) (void)e.ErrorMessage();
  }
  const std::string quoted = rcode::QuoteForError(stream);
  Check(quoted.size() <= 4 * rcode::kMaxQuotedBytes + 3, "QuoteForError quotes too much");
  (void)rcode::BuildCommandLine(stream);
  return 0;
}
