// aibo-teacher's scenario files (clients/teacher/scenario.h) from any text:
// parsing never throws or crashes. A first line "#! key=value" (a TOML
// comment, so the text stays a scenario) is also applied as a command-line
// override, so the fuzzer reaches that path too.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "clients/teacher/scenario.h"
#include "fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text = aibo::fuzz::AsText(data, size);
  std::vector<aibo::teacher::Override> overrides;
  if (text.starts_with("#! ")) {
    const std::string_view first = text.substr(3, text.find('\n') - 3);
    overrides.emplace_back(std::string(first));
  }
  (void)aibo::teacher::ParseScenario(text, "fuzz.toml", overrides);
  return 0;
}
