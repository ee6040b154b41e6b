#include "clients/aiboctl/aiboctl.h"

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "clients/aiboctl/detail/cli.h"
#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/completion.h"
#include "clients/aiboctl/detail/session.h"
#include "clients/aiboctl/detail/settings.h"
#include "common/status.h"

namespace aibo::aiboctl {
namespace {

using detail::CommandResult;
using detail::kDefaultAddr;
using detail::Leaf;
using detail::Session;
using detail::Settings;

// Opens the session (token, TLS roots) and runs the leaf's command in it.
CommandResult RunLeaf(const Leaf& leaf, const Settings& s, std::ostream& out,
                      std::ostream& err) {
  AIBO_ASSIGN_OR_RETURN(Session session, Session::Open(s, leaf.name, out, err));
  return leaf.run(session);
}

std::optional<std::string> ProcessEnv(const std::string& name) {
  const char* v = std::getenv(name.c_str());
  if (v == nullptr || *v == '\0') return std::nullopt;
  return std::string(v);
}

}  // namespace

std::string BashCompletion() {
  detail::Cli cli;
  return detail::BashCompletionScript(cli.app());
}

int Run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
        const Options& options) {
  detail::Cli cli;
  try {
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    cli.app().parse(reversed);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints help to `out` (exit 0) and errors to `err`.
    const int code = cli.app().exit(e, out, err);
    return code == 0 ? kExitOk : kExitUsage;
  }
  if (cli.completion()->parsed()) {
    out << BashCompletion();
    return kExitOk;
  }
  Settings& s = cli.settings();
  const auto env = options.getenv ? options.getenv : ProcessEnv;
  if (s.addr.empty()) s.addr = env("AIBO_ADDR").value_or(kDefaultAddr);
  if (s.token_file.empty()) s.token_file = env("AIBO_TOKEN_FILE").value_or("");
  for (const Leaf& leaf : cli.leaves()) {
    if (!leaf.app->parsed()) continue;
    const CommandResult result = RunLeaf(leaf, s, out, err);
    if (result.ok()) return *result;
    err << "aiboctl " << leaf.name << ": error: " << result.status().message() << '\n';
    return kExitUsage;
  }
  err << "aiboctl: error: no subcommand; run aiboctl --help\n";
  return kExitUsage;
}

}  // namespace aibo::aiboctl
