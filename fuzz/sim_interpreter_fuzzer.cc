// aibo-sim's R-CODE interpreter (rcode_bridge/sim/rcode_interpreter.h) fed
// what a client sends, framed as RcodeServer frames it: every statement gets
// an answer, and the answer is R-CODE the bridge's reader takes without a
// framing error. The world runs at max speed on a clock that never moves, so
// a run depends on the input alone.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz/fuzz_check.h"
#include "rcode_bridge/rcode_reader.h"
#include "rcode_bridge/sim/rcode_interpreter.h"
#include "rcode_bridge/sim/sim_control.h"

using aibo::fuzz::Check;
namespace rcode = aibo::rcode;
namespace sim = aibo::sim;

namespace {

// The robot's reply as the bridge reads it must hold no malformed line.
void CheckWellFramed(std::string_view reply) {
  rcode::LineReader reader;
  std::vector<rcode::ReaderEvent> events;
  reader.Feed(reply, &events);
  reader.Close(&events);
  for (const rcode::ReaderEvent& e : events) {
    Check(e.kind != rcode::EventKind::kOverlong && e.kind != rcode::EventKind::kBinary &&
              e.kind != rcode::EventKind::kTruncated,
          "the interpreter's reply is not well-framed R-CODE");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  sim::SimControlOptions control_options;
  control_options.speed = 0;
  const auto epoch = std::chrono::steady_clock::time_point{};
  control_options.now = [epoch] { return epoch; };
  sim::SimControl control(sim::WorldOptions{}, control_options);
  sim::RcodeInterpreter interpreter(&control);

  CheckWellFramed(interpreter.Connect());
  // As RcodeServer: client lines are at most 127 bytes with their newline.
  rcode::LineReader reader(rcode::ReaderOptions{rcode::kClientMaxLineBytes - 1});
  std::vector<rcode::ReaderEvent> events;
  reader.Feed(aibo::fuzz::AsText(data, size), &events);
  reader.Close(&events);
  for (const rcode::ReaderEvent& e : events) {
    std::string out;
    bool keep_open = true;
    switch (e.kind) {
      case rcode::EventKind::kLine:
      case rcode::EventKind::kError:
        keep_open = interpreter.HandleLine(e.text, &out);
        break;
      case rcode::EventKind::kOverlong:
      case rcode::EventKind::kBinary:
        interpreter.HandleFramingError(e, &out);
        break;
      case rcode::EventKind::kControl:
      case rcode::EventKind::kTruncated:
        break;
    }
    CheckWellFramed(out);
    if (!keep_open) break;
  }
  return 0;
}
