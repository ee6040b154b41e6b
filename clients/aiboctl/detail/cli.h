// Cli: aiboctl's command tree (CLI11): the global options, the subcommands and
// their options, all bound to one Settings, and for each leaf the command
// that runs it.
//
// One Cli per Run() call. Not copyable or movable: the options hold the
// address of its Settings.
#ifndef AIBO_CLIENTS_AIBOCTL_DETAIL_CLI_H_
#define AIBO_CLIENTS_AIBOCTL_DETAIL_CLI_H_

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/session.h"
#include "clients/aiboctl/detail/settings.h"

namespace aibo::aiboctl::detail {

// A subcommand that runs a command (not one that only groups others, as "mode").
struct Leaf {
  CLI::App* app;
  std::string name;  // as messages name it: "mode set"
  std::function<CommandResult(Session&)> run;
};

class Cli {
 public:
  Cli();
  Cli(const Cli&) = delete;
  Cli& operator=(const Cli&) = delete;

  // app().parse() fills settings(); afterwards the leaf given has
  // `app->parsed()`, or completion() has when `completion bash` was given.
  CLI::App& app() { return app_; }
  Settings& settings() { return settings_; }
  const std::vector<Leaf>& leaves() const { return leaves_; }
  CLI::App* completion() const { return completion_; }
  // `config view` and `config use-context`: they need no connection.
  CLI::App* config_view() const { return config_view_; }
  CLI::App* config_use() const { return config_use_; }

 private:
  void Add(CLI::App* a, std::string name, std::function<CommandResult(Session&)> run);
  // Adds the required positional `id` (Settings::id); returns `a`.
  CLI::App* WithId(CLI::App* a, const std::string& what);
  // Adds --max-time (Settings::max_time_s) defaulting to `seconds`.
  void MaxTime(CLI::App* a, double seconds);

  CLI::App app_;
  Settings settings_;
  std::vector<Leaf> leaves_;
  CLI::App* completion_ = nullptr;
  CLI::App* config_view_ = nullptr;
  CLI::App* config_use_ = nullptr;
};

}  // namespace aibo::aiboctl::detail

#endif  // AIBO_CLIENTS_AIBOCTL_DETAIL_CLI_H_
