#include "clients/aiboctl/aiboctl.h"

#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

#include "clients/aiboctl/detail/cli.h"
#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/completion.h"
#include "clients/aiboctl/detail/session.h"
#include "clients/aiboctl/detail/settings.h"
#include "clients/common/environment.h"
#include "common/status.h"

namespace aibo::aiboctl {
namespace {

using detail::CommandResult;
using detail::Leaf;
using detail::Session;
using detail::Settings;

// Opens the session (address, token, TLS files) and runs the leaf's command.
CommandResult RunLeaf(const Leaf& leaf, const Settings& s, std::ostream& out,
                      std::ostream& err, const clients::Getenv& env) {
  AIBO_ASSIGN_OR_RETURN(Session session,
                        Session::Open(s, leaf.name, out, err, {.getenv = env}));
  return leaf.run(session);
}

// How Run ends a command: its exit code, or a usage error written to err.
int Finish(const std::string& name, const CommandResult& result, std::ostream& err) {
  if (result.ok()) return *result;
  err << "aiboctl " << name << ": error: " << result.status().message() << '\n';
  return kExitUsage;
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
  const Settings& s = cli.settings();
  const clients::Getenv env = options.getenv ? options.getenv : clients::ProcessEnv;
  if (cli.config_view()->parsed()) {
    return Finish("config view", detail::CmdConfigView(s, env, out), err);
  }
  if (cli.config_use()->parsed()) {
    return Finish("config use-context", detail::CmdConfigUseContext(s, env, out), err);
  }
  for (const Leaf& leaf : cli.leaves()) {
    if (!leaf.app->parsed()) continue;
    return Finish(leaf.name, RunLeaf(leaf, s, out, err, env), err);
  }
  err << "aiboctl: error: no subcommand; run aiboctl --help\n";
  return kExitUsage;
}

}  // namespace aibo::aiboctl
