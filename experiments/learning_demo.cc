// aibo-demo: the learning core on the thesis's behaviour-sequence task, in-process.
// Teaches five examples by remote control, lets the robot try ten episodes on its
// own with only praise and scolding, then prints what it learnt - and does the
// same with the context-free preference baseline for comparison.
//
// Usage: aibo-demo [--seed N]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "experiments/tasks/behaviour_sequence.h"
#include "learning/learner_config.h"
#include "learning/thesis_settings.h"

namespace {

using namespace aibo;

std::string Join(const std::vector<learning::ActionId>& actions) {
  std::string s;
  for (learning::ActionId a : actions) {
    if (!s.empty()) s += ", ";
    s += learning::ActionName(a);
  }
  return s;
}

int Run(learning::LearnerKind kind, uint64_t seed) {
  learning::LearnerConfig config = learning::BehaviourSequenceConfig();
  config.kind = kind;
  auto learner = learning::MakeLearner(config, {.seed = seed});
  if (!learner.ok()) {
    std::fprintf(stderr, "aibo-demo: %s\n", learner.status().ToString().c_str());
    return 1;
  }
  std::printf("\n== %s learner (seed %llu) ==\n",
              kind == learning::LearnerKind::kTd ? "Q(lambda) + short-term memory"
                                                 : "preference baseline",
              static_cast<unsigned long long>(seed));
  tasks::ProtocolOptions options;
  options.reporter = [](const tasks::EpisodeReport& r) {
    std::printf("  %-10s %-13s %-7s %s\n",
                r.phase == tasks::Phase::kTeach ? "taught" : "on its own",
                r.episode->name.c_str(), r.success ? "praised" : "scolded",
                Join(r.performed).c_str());
  };
  auto result = tasks::RunBehaviourSequence(**learner, options);
  if (!result.ok()) {
    std::fprintf(stderr, "aibo-demo: %s\n", result.status().ToString().c_str());
    return 1;
  }
  const auto episodes = tasks::BehaviourSequenceEpisodes();
  std::printf("  autonomous successes: %d of %d\n", result->autonomous_successes,
              options.autonomous);
  std::printf("  what the greedy policy does now:\n");
  for (size_t i = 0; i < episodes.size(); ++i) {
    std::printf("    %-13s %-5s %s\n", episodes[i].name.c_str(),
                result->greedy_ok[i] ? "ok" : "WRONG",
                Join(result->greedy_actions[i]).c_str());
  }
  const auto& rewards = (*learner)->reward_model();
  std::printf(
      "  reward entries: %zu remote-control, %zu positive final, %zu negative final\n",
      rewards.num_remote_control(), rewards.num_positive(), rewards.num_negative());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else {
      std::fprintf(stderr, "usage: aibo-demo [--seed N]\n");
      return 2;
    }
  }
  std::printf(
      "The thesis's behaviour-sequence task (section 5.3): five taught examples,\n"
      "ten episodes on its own with praise and scolding only.\n");
  if (int rc = Run(aibo::learning::LearnerKind::kTd, seed)) return rc;
  return Run(aibo::learning::LearnerKind::kPreference, seed);
}
