// session.h's public functions; the seed itself is detail::SeedRun
// (detail/seed_run.h).
#include "clients/teacher/session.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include "clients/teacher/detail/processes.h"
#include "clients/teacher/detail/seed_run.h"
#include "common/child_process.h"

namespace aibo::teacher {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

std::string AibodConfig(const Scenario& s, uint64_t seed) {
  return "log_level = \"warn\"\nmetrics_listen = \"\"\nlease_timeout_ms = 5000\n"
         "action_timeout_ms = 30000\nseed = " +
         std::to_string(seed) +
         "\ntouch_feedback = true\npraise_voice_ids = [20, 21]\nscold_voice_ids = [22, "
         "23]\n" +
         // The thesis's person cannot judge an ending the robot reached itself;
         // one who does holds the robot still until the judgement is in, so
         // aibod's step rule alone decides and no time limit is needed.
         (s.teacher.judge_endings ? "ending_feedback_ms = 600000\n\n"
                                  : "ending_feedback_ms = 0\n\n") +
         s.learner_toml;
}

namespace {

// Runs `aibod --print-config` on `config`. OK when aibod takes it;
// INVALID_ARGUMENT with aibod's own last words when it refuses it.
Status AibodTakes(const std::string& aibod, const std::string& config) {
  AIBO_ASSIGN_OR_RETURN(const std::string dir, MakeTempDir("aibo-teacher-check-"));
  struct RemoveDir {
    std::string path;
    ~RemoveDir() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  } remove_dir{dir};
  const std::string config_path = dir + "/aibod.toml", log_path = dir + "/aibod.log";
  AIBO_RETURN_IF_ERROR(WriteFile(config_path, config));
  // The printed config goes to the pipe, which is never read: it fits in it.
  AIBO_ASSIGN_OR_RETURN(
      std::unique_ptr<ChildProcess> p,
      detail::StartChild(aibod, {"--config", config_path, "--print-config"}, true,
                         log_path));
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  while (p->Running() && Clock::now() < deadline) {
    std::this_thread::sleep_for(milliseconds(10));
  }
  if (p->Running()) {
    p->Stop();
    return DeadlineExceededError(aibod + " --print-config did not exit within 30 s");
  }
  const int code = p->Stop();
  if (code == 0) return Status::Ok();
  StatusOr<std::string> log = ReadFile(log_path);
  std::string why = log.ok() ? *log : std::string();
  while (!why.empty() && why.back() == '\n') why.pop_back();
  why = why.substr(why.rfind('\n') + 1);  // npos + 1 == 0: the whole text
  for (const char* prefix : {"critical: ", "INVALID_ARGUMENT: "}) {
    if (why.rfind(prefix, 0) == 0) why = why.substr(std::string(prefix).size());
  }
  if (why.empty()) why = "exit code " + std::to_string(code);
  // aibod exits 2 on a config it refuses.
  if (code == 2) return InvalidArgumentError(why);
  return InternalError(aibod + " --print-config failed: " + why);
}

// A dream phase's options as aibod's [dreaming] defaults: what StartDreaming
// would override them with (server/brain_dreaming.cc), so that aibod checks
// them against the learner as it would when the dream starts.
std::string DreamingToml(const DreamSettings& d) {
  std::string t = "\n[dreaming]\n";
  if (d.sweeps > 0) t += "max_passes = " + std::to_string(d.sweeps) + "\n";
  auto flag = [&t](const char* key, const std::optional<bool>& v) {
    if (v) t += std::string(key) + (*v ? " = true\n" : " = false\n");
  };
  flag("rbf", d.rbf);
  flag("model_replay", d.model_replay);
  flag("fading_memory", d.fading_memory);
  if (!d.rbf_width.empty()) {
    t += "rbf_width = [";
    for (size_t i = 0; i < d.rbf_width.size(); ++i) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%s%.17g", i > 0 ? ", " : "", d.rbf_width[i]);
      t += buf;
    }
    t += "]\n";
  }
  return t;
}

}  // namespace

Status CheckAibodConfig(const Scenario& s, const std::string& aibod) {
  const std::string config = AibodConfig(s, 1);
  Status learner = AibodTakes(aibod, config);
  if (learner.code() == StatusCode::kInvalidArgument)
    return InvalidArgumentError("aibod refuses the scenario's config: " +
                                learner.message());
  AIBO_RETURN_IF_ERROR(learner);
  for (size_t i = 0; i < s.protocol.phases.size(); ++i) {
    const Phase& ph = s.protocol.phases[i];
    if (ph.kind != PhaseKind::kDream) continue;
    Status dream = AibodTakes(aibod, config + DreamingToml(ph.dream));
    if (dream.code() == StatusCode::kInvalidArgument) {
      std::string why = dream.message();
      for (const char* prefix : {"dreaming: ", "dreaming."}) {
        if (why.rfind(prefix, 0) == 0) why = why.substr(std::string(prefix).size());
      }
      return InvalidArgumentError(s.origin + ": " + PhaseField(i, ph.kind) + ": " + why +
                                  " (aibod refuses it for this learner)");
    }
    AIBO_RETURN_IF_ERROR(dream);
  }
  return Status::Ok();
}

int EpisodesPerSeed(const Scenario& s) {
  int n = 0;
  for (int round = 1; round <= s.protocol.rounds; ++round) {
    for (size_t i = s.protocol.StartOf(round); i < s.protocol.phases.size(); ++i) {
      n += s.protocol.phases[i].episodes;
    }
  }
  return n;
}

StatusOr<SeedResult> RunSeed(const SeedOptions& options) {
  detail::SeedRun run(options);
  return run.Run();
}

}  // namespace aibo::teacher
