// The bash completion script for a command tree: subcommands, options and the
// values some options take, after each subcommand path.
//
// Pure function of the tree; thread-safe for different trees.
#ifndef AIBO_CLIENTS_AIBOCTL_DETAIL_COMPLETION_H_
#define AIBO_CLIENTS_AIBOCTL_DETAIL_COMPLETION_H_

#include <CLI/CLI.hpp>
#include <string>

namespace aibo::aiboctl::detail {

// The script `aiboctl completion bash` prints for `app` (Cli's tree); it
// defines _aiboctl and registers it with `complete`.
std::string BashCompletionScript(const CLI::App& app);

}  // namespace aibo::aiboctl::detail

#endif  // AIBO_CLIENTS_AIBOCTL_DETAIL_COMPLETION_H_
