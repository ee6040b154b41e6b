// The bridge's parsing of GET and PRINT replies (rcode_bridge/rcode_reader.h):
// any line either parses or is refused with a short message, and what parses
// reads back the same when printed as the robot prints it.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz/fuzz_check.h"
#include "rcode_bridge/rcode_reader.h"

using aibo::fuzz::Check;
namespace rcode = aibo::rcode;

namespace {

// An error names at most a short prefix of what the robot sent.
void CheckQuotesLittle(const aibo::Status& s) {
  Check(s.message().size() <= 4 * rcode::kMaxQuotedBytes + 100,
        "a reply error quotes too much of the line");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view line = aibo::fuzz::AsText(data, size);

  const aibo::StatusOr<long> get = rcode::ParseGetValue(line);
  if (get.ok()) {
    const aibo::StatusOr<long> again = rcode::ParseGetValue(std::to_string(*get));
    Check(again.ok() && *again == *get, "a GET value does not read back");
    const aibo::StatusOr<long> debug =
        rcode::ParseGetValue("<GET> " + std::to_string(*get));
    Check(debug.ok() && *debug == *get, "a Debug GET value does not read back");
  } else {
    CheckQuotesLittle(get.status());
  }

  for (size_t count = 1; count <= 5; ++count) {
    const aibo::StatusOr<std::vector<int>> values = rcode::ParsePrintValues(line, count);
    if (!values.ok()) {
      CheckQuotesLittle(values.status());
      continue;
    }
    Check(values->size() == count, "PRINT values of the wrong count");
    std::string printed;
    for (const int v : *values)
      printed += (printed.empty() ? "" : " ") + std::to_string(v);
    const aibo::StatusOr<std::vector<int>> again =
        rcode::ParsePrintValues(printed, count);
    Check(again.ok() && *again == *values, "PRINT values do not read back");
  }
  return 0;
}
