// aiboctl: the command-line client of aibod (modes, status, policy, reward
// states, episodes, dreaming, parameters, snapshots, export, health, events).
//
// Run() is the whole program: it parses the arguments, makes the calls and
// writes data to `out` and diagnostics to `err`. It keeps no global state, so
// tests may call it in-process, also from several threads at once (each call
// with its own streams). The JSON shapes and exit codes are documented in
// clients/aiboctl/README.md.
#ifndef AIBO_CLIENTS_AIBOCTL_AIBOCTL_H_
#define AIBO_CLIENTS_AIBOCTL_AIBOCTL_H_

#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace aibo::aiboctl {

// Exit codes: 0 ok, 1 the server or the RPC failed, 2 the command line is wrong.
enum ExitCode : int { kExitOk = 0, kExitServerError = 1, kExitUsage = 2 };

struct Options {
  // Environment look-up (AIBO_ADDR, AIBO_TOKEN_FILE, HOME, ...; see
  // docs/CLIENTS.md); nullptr: the process's.
  std::function<std::optional<std::string>(const std::string&)> getenv;
};

// `args` excludes the program name. Returns an ExitCode.
int Run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
        const Options& options = {});

// The bash completion script (what `aiboctl completion bash` prints).
std::string BashCompletion();

}  // namespace aibo::aiboctl

#endif  // AIBO_CLIENTS_AIBOCTL_AIBOCTL_H_
