// aiboctl's commands: one function per leaf of the command line, each making
// its calls to aibod through a Session and printing the answer (text or JSON,
// README.md has the shapes). The CLI tree (cli.h) says which runs.
//
// Each command uses only its Session, so Run() calls from several threads do
// not interfere.
#ifndef AIBO_CLIENTS_AIBOCTL_DETAIL_COMMANDS_H_
#define AIBO_CLIENTS_AIBOCTL_DETAIL_COMMANDS_H_

#include "clients/aiboctl/aiboctl.h"
#include "clients/aiboctl/detail/session.h"
#include "clients/aiboctl/detail/settings.h"
#include "clients/common/environment.h"
#include "common/status.h"

namespace aibo::aiboctl::detail {

// How a command ends: kExitOk, or kExitServerError once the failure is written
// to err. A non-ok Status is a usage problem found after parsing (a file that
// cannot be read, a --state that does not parse), which Run() reports as exit 2.
using CommandResult = StatusOr<ExitCode>;

// cmd_status.cc
CommandResult CmdStatus(Session& s);
CommandResult CmdModeGet(Session& s);
CommandResult CmdModeSet(Session& s);
// Exit 1 unless the server reports SERVING.
CommandResult CmdHealth(Session& s);

// cmd_policy.cc: the policy for --state/--memory (default: the robot's own).
// Usage error when --state does not parse or --memory names an unknown action.
CommandResult CmdPolicy(Session& s);
CommandResult CmdWhy(Session& s);

// cmd_ambiguities.cc: why --ambiguous, the states judged both ways. Usage
// error when --state or --memory is given too.
CommandResult CmdWhyAmbiguous(Session& s);

// cmd_rewards.cc
CommandResult CmdRewardsList(Session& s);
CommandResult CmdRewardsDelete(Session& s);

// cmd_episodes.cc
CommandResult CmdEpisodesList(Session& s);
CommandResult CmdEpisodesShow(Session& s);
CommandResult CmdEpisodesDelete(Session& s);

// cmd_params.cc
// Which of `params set`'s options the command line gave; only those are sent.
struct ParamsGiven {
  bool alpha = false, gamma = false, lambda = false, beta = false, r_rc = false,
       memory_length = false;
};
CommandResult CmdParamsGet(Session& s);
// Usage error when nothing is given to set.
CommandResult CmdParamsSet(Session& s, const ParamsGiven& given);
CommandResult CmdSnapshot(Session& s);

// cmd_dream.cc
// Exit 1 unless the dream ends installed or empty (nothing to dream over).
CommandResult CmdDreamStart(Session& s);
CommandResult CmdDreamCancel(Session& s);
// Follows the Events stream until the dream ends (installed, empty, cancelled
// or failed) or the mode leaves offline.
CommandResult CmdDreamWatch(Session& s);

// cmd_export.cc: the server's bytes to stdout or --file. Usage error when
// --file cannot be written.
CommandResult CmdExport(Session& s);

// cmd_config.cc: clients.toml, no connection. A usage error (exit 2) when the
// file does not load or, for use-context, has no such context.
CommandResult CmdConfigView(const Settings& s, const clients::Getenv& env,
                            std::ostream& out);
CommandResult CmdConfigUseContext(const Settings& s, const clients::Getenv& env,
                                  std::ostream& out);

// cmd_watch.cc: prints events until --count of them, --for elapsing (both
// exit 0), or the stream failing.
CommandResult CmdWatch(Session& s);

}  // namespace aibo::aiboctl::detail

#endif  // AIBO_CLIENTS_AIBOCTL_DETAIL_COMMANDS_H_
