// The episode protocol: the rounds and phases of a scenario (Run), and one
// episode step by step (RunEpisode) - the person teaching or the robot acting,
// each step judged, the episode ended with the person's last word.
#include <algorithm>
#include <span>

#include "clients/teacher/detail/seed_run.h"
#include "clients/teacher/endings.h"
#include "common/grpc_status.h"
#include "learning/actions.h"

namespace aibo::teacher::detail {
namespace {

constexpr auto kStepTimeout = std::chrono::seconds(30);

}  // namespace

StatusOr<EpisodeOutcome> SeedRun::RunEpisode(PhaseKind kind, const BallPlacement* ball) {
  AIBO_ASSIGN_OR_RETURN(Episode ep, BeginEpisode(kind, ball));
  for (;;) {
    AIBO_RETURN_IF_ERROR(Cancelled());
    const Senses before = SensesAt(ep.id, ep.steps).value_or(latest_frame_);
    Step step;
    AIBO_ASSIGN_OR_RETURN(const bool stepped, ep.teach ? TeachStep(&ep, before, &step)
                                                       : FollowRobotStep(&ep, &step));
    if (!stepped) break;
    AIBO_ASSIGN_OR_RETURN(const StepVerdict v, JudgeStep(&ep, before, step));
    if (v.verdict.done()) {
      AIBO_RETURN_IF_ERROR(EndEpisode(&ep, step, v));
      break;
    }
    AIBO_RETURN_IF_ERROR(BetweenSteps(&ep, v.after));
  }
  return FinishEpisode(ep);
}

StatusOr<SeedRun::Episode> SeedRun::BeginEpisode(PhaseKind kind,
                                                 const BallPlacement* ball) {
  AIBO_RETURN_IF_ERROR(PrepareWorld(ball));
  Episode ep;
  ep.kind = kind;
  ep.ball = ball;
  ep.id = last_episode_;
  chosen_.clear();
  while (teleop_inbox_.Pop(milliseconds(0))) {
  }
  ep.teach = kind == PhaseKind::kTeach;
  ep.evaluate = kind == PhaseKind::kEvaluate;
  ep.combined = kind == PhaseKind::kCombined;
  AIBO_RETURN_IF_ERROR(SetMode(ep.teach ? "teach" : ep.combined ? "combined" : "online"));
  judge_.StartEpisode();
  return ep;
}

StatusOr<bool> SeedRun::TeachStep(Episode* ep, const Senses& before, Step* step) {
  const uint64_t episode = ep->id;
  const uint32_t k = ep->steps;
  step->by_person = true;
  const int want = judge_.Wanted(before);
  if (want < 0) {
    ep->out.verdict = {Verdict::Kind::kFailure, "no rule says what to teach here"};
    return false;
  }
  v1::TeleopRequest r;
  r.set_command(want);
  SendTeleop(r);
  ++ep->out.commands;
  ++row_.teaching_commands;
  std::optional<v1::TeleopUpdate> reply;
  const auto deadline = Clock::now() + kStepTimeout;
  bool released = !lockstep_;  // in lockstep: the command's action, once held
  while (Clock::now() < deadline) {
    std::optional<v1::TeleopUpdate> u =
        teleop_inbox_.Pop(milliseconds(released ? 500 : 2));
    if (!u && !released) {
      AIBO_ASSIGN_OR_RETURN(const v1::LockstepReply l, Lockstep(true));
      released = l.released();
    }
    if (!u) continue;
    if (u->has_rejected()) {
      return FailedPreconditionError("aibod refused the command " +
                                     learning::ActionNameForId(want) + ": " +
                                     u->rejected().message());
    }
    if (u->has_step() && u->step().episode() == episode && u->step().step() == k + 1) {
      reply = u;
      break;
    }
  }
  if (!reply)
    return DeadlineExceededError("taught step did not finish (logs in " + dir_ + ")");
  step->action = reply->step().action().id();
  step->learner_ended = reply->step().episode_ended();
  // The step's reply can overtake the event that says how the episode ended.
  if (step->learner_ended &&
      !Pump([&] { return ended_.count(episode) > 0; }, milliseconds(5000))) {
    return DeadlineExceededError("no end event for episode " + std::to_string(episode) +
                                 " after a taught step ended it");
  }
  if (!Pump([&] { return SensesAt(episode, k + 1).has_value(); }, milliseconds(5000))) {
    return DeadlineExceededError("no state event for a taught step");
  }
  return true;
}

StatusOr<bool> SeedRun::FollowRobotStep(Episode* ep, Step* step) {
  const uint64_t episode = ep->id;
  const uint32_t k = ep->steps;
  // The robot acts; follow its steps on the event stream.
  AIBO_ASSIGN_OR_RETURN(
      const bool ok,
      PumpStep(
          [&] { return SensesAt(episode, k + 1).has_value() || ended_.count(episode); },
          kStepTimeout));
  if (!ok) return DeadlineExceededError("the robot stalled (logs in " + dir_ + ")");
  if (!SensesAt(episode, k + 1)) {
    // Ended without a step (cannot happen in online mode; be safe).
    ep->out.verdict = {Verdict::Kind::kFailure, "episode ended without an action"};
    return false;
  }
  // The action that led here is the last one chosen before the state.
  while (chosen_.size() > 1) chosen_.pop_front();
  step->action = chosen_.empty() ? -1 : chosen_.front().action().id();
  step->by_person =
      !chosen_.empty() && chosen_.front().source() == v1::ACTION_SOURCE_PERSON;
  if (!step->by_person && !chosen_.empty()) {
    const auto& p = chosen_.front().probabilities();
    const auto at = std::find(s_.actions.begin(), s_.actions.end(), step->action);
    step->choice = ClassifyChoice(std::span<const float>(p.data(), p.size()),
                                  static_cast<int>(at - s_.actions.begin()));
  }
  chosen_.clear();
  // Right behind the state: the episode's end, or the next action.
  Pump([&] { return ended_.count(episode) > 0 || !chosen_.empty(); }, milliseconds(1000));
  step->learner_ended = ended_.count(episode) > 0;
  return true;
}

StatusOr<SeedRun::StepVerdict> SeedRun::JudgeStep(Episode* ep, const Senses& before,
                                                  const Step& step) {
  StepVerdict v;
  v.after = *SensesAt(ep->id, ep->steps + 1);
  AIBO_ASSIGN_OR_RETURN(v1::GroundTruth truth, Truth());
  // Until the correction runs, the robot's own choices are not held against it.
  v.tolerated = ep->correcting && !step.by_person;
  // What the person wanted here (asked only when they judge endings by it).
  v.wanted = s_.teacher.judge_endings ? judge_.Wanted(before) : -1;
  v.verdict = judge_.Step(before, step.action, v.after, FactsOf(truth), v.tolerated);
  v.step_verdict = v.verdict.kind;
  if (step.by_person) ep->correcting = false;
  ep->performed += (ep->performed.empty() ? "" : " ") +
                   learning::ActionNameForId(step.action) +
                   (step.choice == PolicyChoice::kNoPreference ? "?"
                    : step.choice == PolicyChoice::kExploring  ? "~"
                                                               : "") +
                   (v.after.count("Pink_Ball") && v.after.at("Pink_Ball") > 0 ? "*" : "");
  ++ep->steps;
  if (step.learner_ended && !v.verdict.done()) {
    v.verdict = {
        Verdict::Kind::kFailure,
        std::string("the robot ended the episode itself (") +
            (ended_[ep->id] == v1::OUTCOME_SUCCESS ? "a positive" : "a negative") +
            " final state) before the behaviour was complete"};
  }
  return v;
}

Status SeedRun::EndEpisode(Episode* ep, const Step& step, const StepVerdict& v) {
  const uint64_t episode = ep->id;
  const uint32_t k = ep->steps;
  ep->out.verdict = v.verdict;
  const bool learner_ended = step.learner_ended;
  const v1::Outcome robot = learner_ended ? ended_[episode] : v1::OUTCOME_NONE;
  if (learner_ended && s_.teacher.judge_endings && !ep->evaluate &&
      (robot == v1::OUTCOME_SUCCESS || robot == v1::OUTCOME_FAILURE)) {
    const EndingJudgement say =
        JudgeEndingOf(robot == v1::OUTCOME_SUCCESS, v.step_verdict,
                      v.tolerated || (v.wanted >= 0 && step.action == v.wanted));
    if (say != EndingJudgement::kNone) {
      AIBO_RETURN_IF_ERROR(
          JudgeEnding(say == EndingJudgement::kPraise, episode, &ep->out));
    }
  }
  if (learner_ended && s_.teacher.remove_wrong_endings && !ep->evaluate &&
      (robot == v1::OUTCOME_SUCCESS || robot == v1::OUTCOME_FAILURE) &&
      WrongEnding(robot == v1::OUTCOME_SUCCESS, v.step_verdict, v.tolerated)) {
    AIBO_RETURN_IF_ERROR(
        RemoveEnding(episode, k, step.action, robot == v1::OUTCOME_SUCCESS, &ep->out));
  }
  if (!learner_ended) {
    const uint64_t judged = senses_at_[{episode, k}].second;
    // Evaluation only judges; a failed demonstration is the person's own,
    // so neither teaches: both end with "episode done".
    if (ep->evaluate || (ep->teach && v.verdict.kind == Verdict::Kind::kFailure)) {
      v1::TeleopRequest r;
      r.mutable_episode_done();
      SendTeleop(r);
      Pump([&] { return ended_.count(episode) > 0; }, milliseconds(5000));
    } else {
      AIBO_RETURN_IF_ERROR(GiveFeedback(v.verdict.kind == Verdict::Kind::kSuccess,
                                        episode, k, judged, &ep->out)
                               .status());
    }
  }
  return Status::Ok();
}

Status SeedRun::BetweenSteps(Episode* ep, const Senses& after) {
  if (int say = judge_.TakeSay(); say >= 0) {
    grpc::ClientContext ctx;
    v1::SayRequest req;
    req.set_voice_id(say);
    v1::SimReply reply;
    AIBO_RETURN_IF_ERROR(FromGrpcStatus(world_->Say(&ctx, req, &reply), "Say"));
  }
  if (ep->ball != nullptr && ep->ball->after_actions == static_cast<int>(ep->steps)) {
    AIBO_RETURN_IF_ERROR(PlaceBall(*ep->ball));
  }
  if (ep->combined && !ep->correcting && !chosen_.empty() &&
      chosen_.back().source() == v1::ACTION_SOURCE_POLICY) {
    // The person overrides a wrong choice: the right command runs next.
    const int want = judge_.Wanted(after);
    if (want >= 0 && want != chosen_.back().action().id()) {
      v1::TeleopRequest r;
      r.set_command(want);
      SendTeleop(r);
      ++ep->out.commands;
      ++row_.teaching_commands;
      ep->correcting = true;
    }
  }
  return Status::Ok();
}

StatusOr<EpisodeOutcome> SeedRun::FinishEpisode(const Episode& ep) {
  const EpisodeOutcome& out = ep.out;
  AIBO_RETURN_IF_ERROR(SetMode("idle"));
  episode_log_ << "round " << row_.round << " " << PhaseKindName(ep.kind) << " ["
               << (ep.ball != nullptr ? ep.ball->name : std::string("-")) << "] "
               << (out.verdict.kind == Verdict::Kind::kSuccess ? "SUCCESS" : "FAILURE")
               << " (" << out.verdict.reason << ")"
               << (out.feedback ? (out.wrong ? " fb-wrong" : " fb") : "")
               << (out.late ? " late" : "") << (out.restated ? " restated" : "")
               << (out.judged ? " judged" : "") << (out.removed ? " removed" : "") << ": "
               << ep.performed << "\n";
  episode_log_.flush();
  ++row_.episodes;
  if (ep.kind == PhaseKind::kTeach) {
    ++row_.demonstrations;
    if (out.verdict.kind == Verdict::Kind::kSuccess) ++row_.demonstrations_succeeded;
  }
  if (o_.on_episode) o_.on_episode();
  return out;
}

StatusOr<SeedResult> SeedRun::Run() {
  AIBO_RETURN_IF_ERROR(StartProcesses());
  AIBO_RETURN_IF_ERROR(Connect());
  const Protocol& p = s_.protocol;
  int teach_index = 0;
  for (int round = 1; round <= p.rounds; ++round) {
    row_ = RoundRow{};
    row_.seed = o_.seed;
    row_.round = round;
    for (size_t i = p.StartOf(round); i < p.phases.size(); ++i) {
      const Phase& ph = p.phases[i];
      if (ph.kind == PhaseKind::kDream) {
        // The baseline (AIBO Explorer's way) has nothing to dream over.
        if (p.dream && s_.learner_kind != "baseline") {
          AIBO_RETURN_IF_ERROR(Dream(ph.dream).WithContext(
              "round " + std::to_string(round) + ", " + PhaseField(i, ph.kind)));
        }
        continue;
      }
      for (int e = 0; e < ph.episodes; ++e) {
        const BallPlacement* ball =
            ChooseBall(ph.kind, ph.kind == PhaseKind::kTeach ? teach_index++ : e);
        StatusOr<EpisodeOutcome> r = RunEpisode(ph.kind, ball);
        if (!r.ok()) {
          // The runner names the seed and its logs.
          return r.status().WithContext("round " + std::to_string(round) + ", " +
                                        std::string(PhaseKindName(ph.kind)) +
                                        " episode " + std::to_string(e + 1));
        }
        if (ph.kind == PhaseKind::kEvaluate) {
          ++row_.evaluations;
          if (r->verdict.kind == Verdict::Kind::kSuccess) ++row_.successes;
        }
      }
    }
    grpc::ClientContext ctx;
    v1::StatusReply st;
    AIBO_RETURN_IF_ERROR(FromGrpcStatus(control_->GetStatus(&ctx, {}, &st), "GetStatus"));
    row_.remote_control_entries = st.remote_control_entries();
    row_.positive_entries = st.positive_final_entries();
    row_.negative_entries = st.negative_final_entries();
    result_.rows.push_back(row_);
  }
  if (lockstep_) {
    AIBO_ASSIGN_OR_RETURN(const v1::LockstepReply l, Lockstep(false));
    result_.held_actions = l.completions();
  }
  Shutdown();
  return result_;
}

}  // namespace aibo::teacher::detail
