#include "clients/aiboctl/aiboctl.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdlib>
#include <functional>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "clients/aiboctl/detail/commands.h"
#include "clients/aiboctl/detail/session.h"
#include "clients/aiboctl/detail/settings.h"
#include "common/status.h"

namespace aibo::aiboctl {
namespace {

using detail::CmdDreamCancel;
using detail::CmdDreamStart;
using detail::CmdDreamWatch;
using detail::CmdEpisodesDelete;
using detail::CmdEpisodesList;
using detail::CmdEpisodesShow;
using detail::CmdExport;
using detail::CmdHealth;
using detail::CmdModeGet;
using detail::CmdModeSet;
using detail::CmdParamsGet;
using detail::CmdParamsSet;
using detail::CmdPolicy;
using detail::CmdRewardsDelete;
using detail::CmdRewardsList;
using detail::CmdSnapshot;
using detail::CmdStatus;
using detail::CmdWatch;
using detail::CmdWhy;
using detail::CommandResult;
using detail::kDefaultAddr;
using detail::kModes;
using detail::Session;
using detail::Settings;

// --- the command line ---

struct Leaf {
  CLI::App* app;
  std::string name;  // "mode set"
  std::function<CommandResult(Session&)> run;
};

class Cli {
 public:
  Cli() : app_("aiboctl: control and inspect aibod, the AIBO learner daemon", "aiboctl") {
    Settings& s = settings_;
    app_.fallthrough();
    app_.require_subcommand(1);
    app_.set_help_all_flag("--help-all", "Print help for all subcommands");
    app_.add_option("--addr", s.addr,
                    "aibod's gRPC address host:port (env AIBO_ADDR; default " +
                        std::string(kDefaultAddr) + ")");
    app_.add_option("--token-file", s.token_file,
                    "File holding the bearer token (env AIBO_TOKEN_FILE)");
    app_.add_option("--timeout", s.timeout_s,
                    "Deadline in seconds for each call (streams: for connecting)")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    app_.add_option("-o,--output", s.output, "Output format: text or json")
        ->check(CLI::IsMember({"text", "json"}))
        ->capture_default_str();
    app_.add_flag("--tls", s.tls, "Connect with TLS (needed off loopback)");
    app_.add_option("--ca-file", s.ca_file, "PEM roots for --tls (default: system)");

    Add(app_.add_subcommand("status", "Mode, robot link, episode, table and store"),
        "status", CmdStatus);

    CLI::App* mode = app_.add_subcommand("mode", "Get or set the learner's mode");
    mode->require_subcommand(1);
    Add(mode->add_subcommand("get", "Print the current mode"), "mode get", CmdModeGet);
    CLI::App* mode_set = mode->add_subcommand("set", "Switch mode");
    mode_set->add_option("mode", s.mode, "idle | teach | online | combined | offline")
        ->required()
        ->check(CLI::IsMember(kModes));
    Add(mode_set, "mode set", CmdModeSet);

    auto state_options = [&s](CLI::App* a) {
      a->add_option("--state", s.state,
                    "Sensor values NAME=VALUE,... (default: the robot's current state)");
      a->add_option("--memory", s.memory,
                    "Short-term memory, newest first: action names or ids a,b,c");
    };
    CLI::App* policy = app_.add_subcommand(
        "policy", "Q-values, probabilities and greedy action for a state");
    state_options(policy);
    Add(policy, "policy", CmdPolicy);
    CLI::App* why =
        app_.add_subcommand("why", "Why the robot would act as it does in a state");
    state_options(why);
    Add(why, "why", CmdWhy);

    CLI::App* episodes = app_.add_subcommand("episodes", "Recorded episodes");
    episodes->require_subcommand(1);
    Add(episodes->add_subcommand("list", "List episodes"), "episodes list",
        CmdEpisodesList);
    Add(WithId(episodes->add_subcommand("show", "Show one episode"), "Episode id"),
        "episodes show", CmdEpisodesShow);
    Add(WithId(episodes->add_subcommand("delete", "Delete one episode"), "Episode id"),
        "episodes delete", CmdEpisodesDelete);

    CLI::App* rewards = app_.add_subcommand("rewards", "The learnt reward states");
    rewards->require_subcommand(1);
    Add(rewards->add_subcommand("list", "List reward states"), "rewards list",
        CmdRewardsList);
    Add(WithId(rewards->add_subcommand("delete", "Delete one reward state"),
               "Reward entry id"),
        "rewards delete", CmdRewardsDelete);

    CLI::App* dream = app_.add_subcommand("dream", "Offline replay (dreaming)");
    dream->require_subcommand(1);
    CLI::App* start = dream->add_subcommand("start", "Dream, showing progress");
    start->add_option("--sweeps", s.sweeps, "Pass limit (default: aibod's [dreaming])")
        ->check(CLI::PositiveNumber);
    start->add_option("--tolerance", s.tolerance,
                      "Stop when no Q-value changed more in a pass")
        ->check(CLI::NonNegativeNumber);
    start->add_option("--rbf", s.rbf, "RBF generalization over continuous sensors")
        ->check(CLI::IsMember({"on", "off"}));
    start->add_option("--fading", s.fading, "Fading short-term memory")
        ->check(CLI::IsMember({"on", "off"}));
    start->add_option("--model-replay", s.model_replay,
                      "Prioritized sweeping over the learnt model")
        ->check(CLI::IsMember({"on", "off"}));
    start->add_option("--outcome", s.dream_outcomes, "Only episodes with this outcome")
        ->check(CLI::IsMember({"success", "failure", "aborted", "none"}));
    start->add_option("--recorded-in", s.dream_modes,
                      "Only episodes recorded in this mode")
        ->check(CLI::IsMember({"teach", "online", "combined", "idle", "offline"}));
    start->add_option("--since-us", s.dream_since_us,
                      "Only episodes that ended at/after this time (microseconds since "
                      "the epoch)");
    MaxTime(start, 3600);
    Add(start, "dream start", CmdDreamStart);
    Add(dream->add_subcommand("cancel", "Stop dreaming"), "dream cancel", CmdDreamCancel);
    CLI::App* dwatch =
        dream->add_subcommand("watch", "Follow a dream another client started");
    MaxTime(dwatch, 3600);
    Add(dwatch, "dream watch", CmdDreamWatch);

    CLI::App* params = app_.add_subcommand("params", "Learning parameters");
    params->require_subcommand(1);
    Add(params->add_subcommand("get", "Print the parameters"), "params get",
        CmdParamsGet);
    CLI::App* pset = params->add_subcommand("set", "Change parameters");
    CLI::Option* alpha = pset->add_option("--alpha", s.alpha, "Learning rate");
    CLI::Option* gamma = pset->add_option("--gamma", s.gamma, "Discount");
    CLI::Option* lambda = pset->add_option("--lambda", s.lambda, "Trace decay");
    CLI::Option* beta = pset->add_option("--beta", s.beta, "Softmax inverse temperature");
    CLI::Option* r_rc = pset->add_option("--r-rc", s.r_rc, "Remote-control reward");
    CLI::Option* memory_length =
        pset->add_option("--memory-length", s.memory_length, "Short-term memory 0-10");
    pset->add_flag("--reset-table", s.reset_table, "Start from an empty Q-table");
    Add(pset, "params set", [=](Session& x) {
      return CmdParamsSet(x, {.alpha = alpha->count() > 0,
                              .gamma = gamma->count() > 0,
                              .lambda = lambda->count() > 0,
                              .beta = beta->count() > 0,
                              .r_rc = r_rc->count() > 0,
                              .memory_length = memory_length->count() > 0});
    });

    Add(app_.add_subcommand("snapshot", "Write a Q-table snapshot now"), "snapshot",
        CmdSnapshot);

    CLI::App* exp = app_.add_subcommand("export", "Export the experience store");
    exp->add_option("--format", s.format, "jsonl or csv")
        ->check(CLI::IsMember({"jsonl", "csv"}))
        ->capture_default_str();
    exp->add_option("-f,--file", s.file, "Write here instead of stdout");
    MaxTime(exp, 600);
    Add(exp, "export", CmdExport);

    CLI::App* health = app_.add_subcommand("health", "grpc.health.v1 check");
    health->add_option("--service", s.service, "Service name (default: the server)");
    Add(health, "health", CmdHealth);

    CLI::App* watch = app_.add_subcommand("watch", "Live tail of aibod's events");
    watch->add_flag("--frames", s.with_frames, "Include sensor frames");
    watch->add_option("--for", s.for_s, "Stop after this many seconds (default: never)")
        ->check(CLI::NonNegativeNumber);
    watch->add_option("--count", s.count, "Stop after this many events");
    Add(watch, "watch", CmdWatch);

    CLI::App* completion = app_.add_subcommand("completion", "Print a shell completion");
    completion->add_option("shell", s.shell, "Only bash")
        ->check(CLI::IsMember({"bash"}))
        ->capture_default_str();
    completion_ = completion;
  }

  CLI::App& app() { return app_; }
  Settings& settings() { return settings_; }
  const std::vector<Leaf>& leaves() const { return leaves_; }
  CLI::App* completion() const { return completion_; }

 private:
  void Add(CLI::App* a, std::string name, std::function<CommandResult(Session&)> run) {
    leaves_.push_back({a, std::move(name), std::move(run)});
  }
  CLI::App* WithId(CLI::App* a, const std::string& what) {
    a->add_option("id", settings_.id, what)->required();
    return a;
  }
  void MaxTime(CLI::App* a, double seconds) {
    a->add_option("--max-time", settings_.max_time_s, "Deadline of the whole stream, s")
        ->check(CLI::PositiveNumber)
        ->default_val(seconds);
  }

  CLI::App app_;
  Settings settings_;
  std::vector<Leaf> leaves_;
  CLI::App* completion_ = nullptr;
};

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

// Words completing after `path` ("" top level, "mode set", ...).
void CollectCompletion(const CLI::App* app, const std::string& path,
                       std::vector<std::string> inherited,
                       std::vector<std::pair<std::string, std::string>>* out) {
  std::vector<std::string> words;
  for (const CLI::App* sub : app->get_subcommands({})) words.push_back(sub->get_name());
  for (const CLI::Option* o : app->get_options()) {
    if (o->get_lnames().empty() && o->get_snames().empty()) continue;
    for (const auto& l : o->get_lnames()) inherited.push_back("--" + l);
  }
  std::sort(inherited.begin(), inherited.end());
  inherited.erase(std::unique(inherited.begin(), inherited.end()), inherited.end());
  if (path == "mode set") words.insert(words.end(), kModes.begin(), kModes.end());
  if (path == "completion") words.push_back("bash");
  words.insert(words.end(), inherited.begin(), inherited.end());
  std::string joined;
  for (const auto& w : words) joined += (joined.empty() ? "" : " ") + w;
  out->emplace_back(path, joined);
  for (const CLI::App* sub : app->get_subcommands({})) {
    CollectCompletion(sub, path.empty() ? sub->get_name() : path + " " + sub->get_name(),
                      inherited, out);
  }
}

}  // namespace

std::string BashCompletion() {
  Cli cli;
  std::vector<std::pair<std::string, std::string>> paths;
  CollectCompletion(&cli.app(), "", {}, &paths);
  std::ostringstream o;
  o << "# bash completion for aiboctl; generated by `aiboctl completion bash`.\n"
       "# Install: copy to /usr/share/bash-completion/completions/aiboctl\n"
       "_aiboctl() {\n"
       "  local cur prev path w i words\n"
       "  cur=\"${COMP_WORDS[COMP_CWORD]}\"\n"
       "  prev=\"${COMP_WORDS[COMP_CWORD-1]}\"\n"
       "  case \"$prev\" in\n"
       "    -o|--output) COMPREPLY=($(compgen -W \"text json\" -- \"$cur\")); return ;;\n"
       "    --format) COMPREPLY=($(compgen -W \"jsonl csv\" -- \"$cur\")); return ;;\n"
       "    --rbf|--fading|--model-replay) COMPREPLY=($(compgen -W \"on off\" -- "
       "\"$cur\")); return ;;\n"
       "    --outcome) COMPREPLY=($(compgen -W \"success failure aborted none\" -- "
       "\"$cur\")); return ;;\n"
       "    --recorded-in) COMPREPLY=($(compgen -W \"teach online combined idle offline\" "
       "-- \"$cur\")); return ;;\n"
       "    --token-file|--ca-file|-f|--file) COMPREPLY=($(compgen -f -- \"$cur\")); "
       "return ;;\n"
       "    --addr|--timeout|--state|--memory|--max-time|--for|--count|--sweeps|"
       "--service|--alpha|--gamma|--lambda|--beta|--r-rc|--memory-length|--tolerance|"
       "--since-us) return ;;\n"
       "  esac\n"
       "  path=\"\"\n"
       "  for ((i = 1; i < COMP_CWORD; i++)); do\n"
       "    w=\"${COMP_WORDS[i]}\"\n"
       "    case \"${path:+$path }$w\" in\n";
  std::string alternatives;
  for (const auto& [path, words] : paths) {
    if (path.empty()) continue;
    alternatives += (alternatives.empty() ? "" : "|") + ("\"" + path + "\"");
  }
  o << "      " << alternatives << ") path=\"${path:+$path }$w\" ;;\n"
    << "    esac\n"
       "  done\n"
       "  case \"$path\" in\n";
  for (const auto& [path, words] : paths) {
    o << "    \"" << path << "\") words=\"" << words << "\" ;;\n";
  }
  o << "  esac\n"
       "  COMPREPLY=($(compgen -W \"$words\" -- \"$cur\"))\n"
       "}\n"
       "complete -F _aiboctl aiboctl\n";
  return o.str();
}

int Run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
        const Options& options) {
  Cli cli;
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
