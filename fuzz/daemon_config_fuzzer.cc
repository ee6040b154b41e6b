// aibod's TOML config (server/daemon_config.h) from any text: parsing never
// throws or crashes, and a config that parses and validates prints as TOML
// that reads back to the same config.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_check.h"
#include "server/daemon_config.h"

using aibo::fuzz::Check;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  aibo::server::DaemonConfig config = aibo::server::DefaultDaemonConfig();
  if (!aibo::server::ParseDaemonConfig(aibo::fuzz::AsText(data, size), &config).ok()) {
    return 0;
  }
  if (!aibo::server::ValidateDaemonConfig(config).ok()) return 0;
  const std::string text = aibo::server::DaemonConfigToToml(config);
  aibo::server::DaemonConfig back = aibo::server::DefaultDaemonConfig();
  const aibo::Status s = aibo::server::ParseDaemonConfig(text, &back);
  Check(s.ok(), "a valid config's TOML does not parse: " + s.ToString());
  Check(aibo::server::DaemonConfigToToml(back) == text,
        "a valid config does not read back");
  Check(aibo::server::LiveChanges(config, back).empty() &&
            aibo::server::RestartChanges(config, back).empty(),
        "a config read back differs in a field");
  return 0;
}
