#include "clients/aiboctl/detail/cli.h"

#include <string>
#include <utility>

#include "clients/common/connection_flags.h"

namespace aibo::aiboctl::detail {

Cli::Cli()
    : app_("aiboctl: control and inspect aibod, the AIBO learner daemon", "aiboctl") {
  Settings& s = settings_;
  app_.fallthrough();
  app_.require_subcommand(1);
  app_.set_help_all_flag("--help-all", "Print help for all subcommands");
  clients::AddConnectionFlags(&app_, &s.connection);
  app_.add_option("--timeout", s.timeout_s,
                  "Deadline in seconds for each call (streams: for connecting)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app_.add_option("-o,--output", s.output, "Output format: text or json")
      ->check(CLI::IsMember({"text", "json"}))
      ->capture_default_str();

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
    CLI::Option* state = a->add_option(
        "--state", s.state,
        "Sensor values NAME=VALUE,... (default: the robot's current state)");
    CLI::Option* memory =
        a->add_option("--memory", s.memory,
                      "Short-term memory, newest first: action names or ids a,b,c");
    a->add_option("--state-key", s.key,
                  "Instead: the state with this key, as `rewards list` and `episodes "
                  "show` print it")
        ->excludes(state)
        ->excludes(memory);
  };
  CLI::App* policy = app_.add_subcommand(
      "policy", "Q-values, probabilities and greedy action for a state");
  state_options(policy);
  Add(policy, "policy", CmdPolicy);
  CLI::App* why =
      app_.add_subcommand("why", "Why the robot would act as it does in a state");
  state_options(why);
  why->add_flag("--ambiguous", s.ambiguous,
                "Instead: the states praised after one history and scolded after "
                "another, and the sensor that differed");
  Add(why, "why",
      [](Session& x) { return x.settings().ambiguous ? CmdWhyAmbiguous(x) : CmdWhy(x); });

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
  start
      ->add_option("--tolerance", s.tolerance,
                   "Stop when no Q-value changed more in a pass")
      ->check(CLI::NonNegativeNumber);
  start->add_option("--rbf", s.rbf, "RBF generalization over continuous sensors")
      ->check(CLI::IsMember({"on", "off"}));
  start->add_option("--fading", s.fading, "Fading short-term memory")
      ->check(CLI::IsMember({"on", "off"}));
  start
      ->add_option("--model-replay", s.model_replay,
                   "Prioritized sweeping over the learnt model")
      ->check(CLI::IsMember({"on", "off"}));
  start->add_option("--outcome", s.dream_outcomes, "Only episodes with this outcome")
      ->check(CLI::IsMember({"success", "failure", "aborted", "none"}));
  start->add_option("--recorded-in", s.dream_modes, "Only episodes recorded in this mode")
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
  Add(params->add_subcommand("get", "Print the parameters"), "params get", CmdParamsGet);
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

  CLI::App* config =
      app_.add_subcommand("config", "The contexts of clients.toml (docs/CLIENTS.md)");
  config->require_subcommand(1);
  config_view_ = config->add_subcommand(
      "view", "Print the file's contexts and which is current (never a token)");
  config_use_ = config->add_subcommand("use-context", "Make a context the current one");
  config_use_->add_option("name", s.context_name, "The context's name")->required();

  CLI::App* completion = app_.add_subcommand("completion", "Print a shell completion");
  completion->add_option("shell", s.shell, "Only bash")
      ->check(CLI::IsMember({"bash"}))
      ->capture_default_str();
  completion_ = completion;
}

void Cli::Add(CLI::App* a, std::string name, std::function<CommandResult(Session&)> run) {
  leaves_.push_back({a, std::move(name), std::move(run)});
}

CLI::App* Cli::WithId(CLI::App* a, const std::string& what) {
  a->add_option("id", settings_.id, what)->required();
  return a;
}

void Cli::MaxTime(CLI::App* a, double seconds) {
  a->add_option("--max-time", settings_.max_time_s, "Deadline of the whole stream, s")
      ->check(CLI::PositiveNumber)
      ->default_val(seconds);
}

}  // namespace aibo::aiboctl::detail
