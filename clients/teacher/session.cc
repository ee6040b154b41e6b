#include "clients/teacher/session.h"

#include <grpcpp/grpcpp.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "aibo/v1/policy.grpc.pb.h"
#include "aibo/v1/sim.grpc.pb.h"
#include "aibo/v1/teleop.grpc.pb.h"
#include "clients/common/aibod_channel.h"
#include "clients/teacher/endings.h"
#include "clients/teacher/judge.h"
#include "clients/teacher/policy_choice.h"
#include "clients/teacher/process.h"
#include "common/rng.h"
#include "learning/actions.h"

namespace aibo::teacher {
namespace {

namespace v1 = aibo::v1;
using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

constexpr double kPi = 3.14159265358979323846;
constexpr auto kStepTimeout = std::chrono::seconds(30);
constexpr auto kStartTimeout = std::chrono::seconds(60);

Status FromGrpc(const grpc::Status& s, const std::string& what) {
  if (s.ok()) return Status::Ok();
  return Status(static_cast<StatusCode>(s.error_code()), what + ": " + s.error_message());
}

Senses ToSenses(const v1::SensorFrame& f) {
  Senses s;
  for (const auto& v : f.values()) {
    if (v.value_case() == v1::SensorValue::kRaw)
      s[v.name()] = static_cast<double>(v.raw());
    if (v.value_case() == v1::SensorValue::kReal) s[v.name()] = v.real();
  }
  return s;
}

// A queue one reader thread fills.
template <typename T>
class Inbox {
 public:
  void Push(T v) {
    std::lock_guard<std::mutex> lock(mu_);
    items_.push_back(std::move(v));
    cv_.notify_all();
  }
  void Close() {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
    cv_.notify_all();
  }
  // The next item; nullopt after `timeout` or once closed and drained.
  std::optional<T> Pop(milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    if (!cv_.wait_for(lock, timeout, [&] { return !items_.empty() || closed_; })) {
      return std::nullopt;
    }
    if (items_.empty()) return std::nullopt;
    T v = std::move(items_.front());
    items_.pop_front();
    return v;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<T> items_;
  bool closed_ = false;
};

// What one evaluation or training episode came to.
struct EpisodeOutcome {
  Verdict verdict;
  int commands = 0;
  bool feedback = false;
  bool wrong = false;
  bool removed = false;  // the person deleted the final entry the robot ended at
  bool judged = false;   // the person judged the ending the robot reached itself
  bool late = false;     // the praise or scolding reached a later step than judged
  bool restated = false;  // it reached the judged step, in another state
};

class SeedRun {
 public:
  explicit SeedRun(const SeedOptions& o)
      : o_(o), s_(*o.scenario), judge_(&s_.behaviour), rng_(o.seed * 7919 + 17) {}
  ~SeedRun() { Shutdown(); }

  StatusOr<SeedResult> Run();

 private:
  Status StartProcesses();
  Status Connect();
  void Shutdown();
  Status SetMode(const std::string& mode);
  StatusOr<v1::GroundTruth> Truth();
  WorldFacts FactsOf(const v1::GroundTruth& g) const;
  Status PrepareWorld(const BallPlacement* ball);
  Status PlaceBall(const BallPlacement& ball);
  const BallPlacement* ChooseBall(PhaseKind kind, int index);
  StatusOr<EpisodeOutcome> RunEpisode(PhaseKind kind, const BallPlacement* ball);
  // Gives final feedback to the episode's judged step.
  // judged_step: the step whose state (judged_state) the person judged.
  StatusOr<bool> GiveFeedback(bool positive, uint64_t episode, uint32_t judged_step,
                              uint64_t judged_state, EpisodeOutcome* out);
  // The person's feedback as given: reversed at teacher.wrong_feedback (and
  // marked so in `out`).
  bool AsGiven(bool positive, EpisodeOutcome* out);
  // Returns the request's seq: aibod's answer to it carries the same one.
  uint64_t SendPraiseOrScold(bool positive);
  // Praises or scolds the ending the robot reached itself in `episode`
  // (teacher.judge_endings).
  Status JudgeEnding(bool positive, uint64_t episode, EpisodeOutcome* out);
  // Deletes the final entry the robot ended `episode` at after `steps` actions,
  // the last being `action` (teacher.remove_wrong_endings).
  Status RemoveEnding(uint64_t episode, uint32_t steps, int action, bool robot_positive,
                      EpisodeOutcome* out);
  Status Dream(const DreamSettings& d);
  // Returns the seq the request was sent with.
  uint64_t SendTeleop(v1::TeleopRequest r);
  // Processes events until `done` or the timeout; false on timeout.
  bool Pump(const std::function<bool()>& done, milliseconds timeout);
  // As Pump, for a wait on the robot's step: in lockstep it also releases the
  // action the world holds (once), which is the step's. A step that does not
  // move the robot is never held, and is not released.
  StatusOr<bool> PumpStep(const std::function<bool()>& done, milliseconds timeout);
  // Lockstep (world.speed = "max"): turns it on (it stays on for the run),
  // releasing the held action when `release`; the reply is the world's state.
  StatusOr<v1::LockstepReply> Lockstep(bool release);
  void Handle(const v1::Event& e);
  std::optional<Senses> SensesAt(uint64_t episode, uint32_t step) const;
  Status Cancelled() const;

  const SeedOptions& o_;
  const Scenario& s_;
  // At max speed the world waits for the person to judge each step.
  const bool lockstep_ = s_.world.speed == 0;
  Judge judge_;
  Rng rng_;
  std::string dir_;

  std::unique_ptr<Process> sim_, aibod_, bridge_;
  std::string robot_addr_, control_addr_, aibod_addr_;
  std::unique_ptr<v1::Control::Stub> control_;
  std::unique_ptr<v1::SimWorld::Stub> world_;
  std::unique_ptr<v1::Teleop::Stub> teleop_stub_;
  std::unique_ptr<v1::Events::Stub> events_stub_;
  std::unique_ptr<v1::Policy::Stub> policy_;

  // Events: read on their own thread, handled on the seed's thread.
  grpc::ClientContext events_ctx_;
  std::unique_ptr<grpc::ClientReader<v1::Event>> events_;
  std::thread events_reader_;
  Inbox<v1::Event> event_inbox_;
  Senses latest_frame_;
  std::map<std::pair<uint64_t, uint32_t>, std::pair<Senses, uint64_t>> senses_at_;
  std::map<uint64_t, v1::Outcome> ended_;
  std::map<uint64_t, uint32_t> steps_in_;  // transitions seen per episode
  uint64_t last_episode_ = 0;
  uint64_t frames_ = 0, states_ = 0;
  std::deque<v1::ActionChosen> chosen_;

  // Teleop: one stream held for the whole run, renewed by a heartbeat.
  grpc::ClientContext teleop_ctx_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::TeleopRequest, v1::TeleopUpdate>> teleop_;
  std::thread teleop_reader_, heartbeat_;
  std::mutex teleop_mu_;
  Inbox<v1::TeleopUpdate> teleop_inbox_;
  std::atomic<bool> stopping_{false};
  uint64_t seq_ = 1;

  SeedResult result_;
  RoundRow row_;
  std::ofstream episode_log_;  // one line per episode, for a person to read
};

Status SeedRun::Cancelled() const {
  if (o_.cancel != nullptr && o_.cancel->load()) return CancelledError("run cancelled");
  return Status::Ok();
}

Status SeedRun::StartProcesses() {
  dir_ = o_.work_dir;
  mkdir(dir_.c_str(), 0755);
  const std::string state = dir_ + "/state";
  mkdir(state.c_str(), 0755);
  const World& w = s_.world;
  std::vector<std::string> sim_args = {
      "--port",           "0",
      "--control-listen", "127.0.0.1:0",
      "--seed",           std::to_string(o_.seed),
      "--speed",          w.speed == 0 ? std::string("max") : std::to_string(w.speed),
      "--noise",          std::to_string(w.noise),
      "--yard-width",     std::to_string(w.yard_width_mm),
      "--yard-depth",     std::to_string(w.yard_depth_mm),
      "--no-ball"};
  if (w.busy_lab) sim_args.push_back("--busy-lab");
  episode_log_.open(dir_ + "/episodes.log", std::ios::app);
  AIBO_ASSIGN_OR_RETURN(
      sim_, Process::Start(o_.binaries.sim, sim_args, true, dir_ + "/aibo-sim.log"));
  for (std::string* addr : {&robot_addr_, &control_addr_}) {
    StatusOr<std::string> line = sim_->ReadLine(milliseconds(20000));
    if (!line.ok())
      return line.status().WithContext("aibo-sim (log " + dir_ + "/aibo-sim.log)");
    *addr = line->substr(line->rfind(' ') + 1);
  }
  const std::string config = AibodConfig(s_, o_.seed);
  const std::string config_path = dir_ + "/aibod.toml";
  AIBO_RETURN_IF_ERROR(WriteFile(config_path, config));
  const std::string port_file = dir_ + "/aibod.port";
  std::remove(port_file.c_str());
  AIBO_ASSIGN_OR_RETURN(
      aibod_,
      Process::Start(o_.binaries.aibod,
                     {"--config", config_path, "--listen", "127.0.0.1:0", "--port-file",
                      port_file, "--state-dir", state, "--metrics-listen", "off"},
                     false, dir_ + "/aibod.log"));
  StatusOr<int> port = WaitForPortFile(port_file, milliseconds(30000), aibod_.get());
  if (!port.ok()) {
    StatusOr<std::string> text = ReadFile(dir_ + "/aibod.log");
    std::string log = text.ok() ? *text : std::string();
    while (!log.empty() && log.back() == '\n') log.pop_back();
    const size_t nl = log.rfind('\n');
    return port.status().WithContext("aibod (log " + dir_ + "/aibod.log" +
                                     (log.empty() ? "" : ": " + log.substr(nl + 1)) +
                                     ")");
  }
  aibod_addr_ = "127.0.0.1:" + std::to_string(*port);
  std::vector<std::string> bridge_args = {
      "--robot",   robot_addr_,         "--aibod",      aibod_addr_,
      "--actions", o_.binaries.actions, "--frame-rate", "20"};
  // A held action waits for the person: give it aibod's time, not the bridge's,
  // and poll it often, since it finishes at the first poll after its release.
  if (lockstep_) {
    bridge_args.insert(bridge_args.end(),
                       {"--action-timeout", "30000", "--wait-poll", "5"});
  }
  AIBO_ASSIGN_OR_RETURN(bridge_, Process::Start(o_.binaries.bridge, bridge_args, false,
                                                dir_ + "/rcode-bridge.log"));
  return Status::Ok();
}

Status SeedRun::Connect() {
  auto channel = grpc::CreateChannel(aibod_addr_, grpc::InsecureChannelCredentials());
  control_ = v1::Control::NewStub(channel);
  teleop_stub_ = v1::Teleop::NewStub(channel);
  events_stub_ = v1::Events::NewStub(channel);
  policy_ = v1::Policy::NewStub(channel);
  world_ = v1::SimWorld::NewStub(
      grpc::CreateChannel(control_addr_, grpc::InsecureChannelCredentials()));
  if (lockstep_) AIBO_RETURN_IF_ERROR(Lockstep(false).status());
  // aibod writes its port before it has built the learner; until it serves,
  // every call is UNAVAILABLE ("aibod is starting"), streams included, and a
  // call in flight as its start-up server hands over may come back CANCELLED.
  // With many seeds starting at once on a loaded machine that takes a while.
  const grpc::Status serving = clients::RetryWhileStarting(
      [this] {
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
        v1::StatusReply st;
        return control_->GetStatus(&ctx, {}, &st);
      },
      kStartTimeout, milliseconds(50),
      [this] { return o_.cancel != nullptr && o_.cancel->load(); });
  AIBO_RETURN_IF_ERROR(Cancelled());
  if (!serving.ok()) {
    return FromGrpc(serving, "GetStatus").WithContext("aibod (logs in " + dir_ + ")");
  }
  v1::SubscribeRequest sub;
  events_ = events_stub_->Subscribe(&events_ctx_, sub);
  events_reader_ = std::thread([this] {
    v1::Event e;
    while (events_->Read(&e)) event_inbox_.Push(e);
    event_inbox_.Close();
  });
  teleop_ = teleop_stub_->Drive(&teleop_ctx_);
  teleop_reader_ = std::thread([this] {
    v1::TeleopUpdate u;
    while (teleop_->Read(&u)) teleop_inbox_.Push(u);
    teleop_inbox_.Close();
  });
  std::optional<v1::TeleopUpdate> accepted;
  while ((accepted = teleop_inbox_.Pop(milliseconds(10000))) &&
         !accepted->has_accepted()) {
  }
  if (!accepted) return UnavailableError("aibod did not grant the teleop lease");
  heartbeat_ = std::thread([this] {
    while (!stopping_.load()) {
      std::this_thread::sleep_for(milliseconds(200));
      if (stopping_.load()) break;
      v1::TeleopRequest r;
      r.mutable_heartbeat();
      SendTeleop(r);
    }
  });
  // The robot is linked once aibod learns from the bridge's frames.
  if (!Pump([this] { return states_ > 2; }, milliseconds(30000))) {
    return UnavailableError(
        "the robot never linked: no states from its frames (logs in " + dir_ + ")");
  }
  grpc::ClientContext ctx;
  v1::StatusReply st;
  AIBO_RETURN_IF_ERROR(FromGrpc(control_->GetStatus(&ctx, {}, &st), "GetStatus"));
  if (!st.robot_linked()) return UnavailableError("aibod reports no robot link");
  return Status::Ok();
}

void SeedRun::Shutdown() {
  if (stopping_.exchange(true)) return;
  if (heartbeat_.joinable()) heartbeat_.join();
  if (teleop_) {
    {
      std::lock_guard<std::mutex> lock(teleop_mu_);
      teleop_->WritesDone();
    }
    teleop_ctx_.TryCancel();
  }
  if (teleop_reader_.joinable()) teleop_reader_.join();
  if (events_) events_ctx_.TryCancel();
  if (events_reader_.joinable()) events_reader_.join();
  if (bridge_) bridge_->Stop();
  if (aibod_) aibod_->Stop(std::chrono::seconds(10));
  if (sim_) sim_->Stop();
}

uint64_t SeedRun::SendTeleop(v1::TeleopRequest r) {
  std::lock_guard<std::mutex> lock(teleop_mu_);
  const uint64_t seq = seq_++;
  r.set_seq(seq);
  teleop_->Write(r);
  return seq;
}

void SeedRun::Handle(const v1::Event& e) {
  switch (e.kind_case()) {
    case v1::Event::kFrame:
      latest_frame_ = ToSenses(e.frame());
      ++frames_;
      break;
    case v1::Event::kState:
      senses_at_[{e.state().episode(), e.state().step()}] = {latest_frame_,
                                                             e.state().state()};
      last_episode_ = e.state().episode();
      steps_in_[last_episode_] = std::max(steps_in_[last_episode_], e.state().step());
      ++states_;
      break;
    case v1::Event::kEpisodeEnd:
      ended_[e.episode_end().episode()] = e.episode_end().outcome();
      break;
    case v1::Event::kAction:
      chosen_.push_back(e.action());
      break;
    default:
      break;
  }
}

bool SeedRun::Pump(const std::function<bool()>& done, milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (!done()) {
    const auto left = std::chrono::duration_cast<milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    std::optional<v1::Event> e = event_inbox_.Pop(left);
    if (!e) return done();
    Handle(*e);
  }
  return true;
}

StatusOr<bool> SeedRun::PumpStep(const std::function<bool()>& done,
                                 milliseconds timeout) {
  if (!lockstep_) return Pump(done, timeout);
  const auto deadline = Clock::now() + timeout;
  // Until aibod has sent the step's action there is nothing to release: look
  // again every few milliseconds.
  while (!Pump(done, milliseconds(2))) {
    if (Clock::now() >= deadline) return false;
    AIBO_ASSIGN_OR_RETURN(const v1::LockstepReply r, Lockstep(true));
    if (r.released()) {
      return Pump(done,
                  std::chrono::duration_cast<milliseconds>(deadline - Clock::now()));
    }
  }
  return true;
}

StatusOr<v1::LockstepReply> SeedRun::Lockstep(bool release) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::LockstepRequest req;
  req.set_enabled(true);
  req.set_release(release);
  v1::LockstepReply reply;
  AIBO_RETURN_IF_ERROR(FromGrpc(world_->Lockstep(&ctx, req, &reply), "Lockstep"));
  return reply;
}

std::optional<Senses> SeedRun::SensesAt(uint64_t episode, uint32_t step) const {
  auto it = senses_at_.find({episode, step});
  if (it == senses_at_.end()) return std::nullopt;
  return it->second.first;
}

Status SeedRun::SetMode(const std::string& mode) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  v1::SetModeRequest req;
  req.set_mode(mode);
  v1::ModeReply reply;
  return FromGrpc(control_->SetMode(&ctx, req, &reply), "SetMode " + mode);
}

StatusOr<v1::GroundTruth> SeedRun::Truth() {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::GroundTruth g;
  AIBO_RETURN_IF_ERROR(FromGrpc(world_->GetGroundTruth(&ctx, {}, &g), "GetGroundTruth"));
  return g;
}

WorldFacts SeedRun::FactsOf(const v1::GroundTruth& g) const {
  const double x = g.pose().x_m() * 1000, y = g.pose().y_m() * 1000;
  const World& w = s_.world;
  WorldFacts f;
  f.in_yard = x > 0 && x < w.yard_width_mm && y > 0 && y < w.yard_depth_mm;
  // A wall stops the body at its radius; touching it is a hit. The open side
  // (y = 0) has no wall.
  const double margin = w.body_radius_mm + 3.0;
  if (y > -w.body_radius_mm && y < w.yard_depth_mm + w.body_radius_mm) {
    f.wall_hit = std::abs(x) < margin || std::abs(w.yard_width_mm - x) < margin;
  }
  if (x > -w.body_radius_mm && x < w.yard_width_mm + w.body_radius_mm) {
    f.wall_hit = f.wall_hit || std::abs(w.yard_depth_mm - y) < margin;
  }
  return f;
}

Status SeedRun::PlaceBall(const BallPlacement& b) {
  auto place = [&](double x_mm, double y_mm) -> Status {
    grpc::ClientContext ctx;
    v1::PlaceBallRequest req;
    const World& w = s_.world;
    req.mutable_position()->set_x_m(std::clamp(x_mm, 50.0, w.yard_width_mm - 50.0) /
                                    1000);
    req.mutable_position()->set_y_m(std::clamp(y_mm, 50.0, w.yard_depth_mm - 50.0) /
                                    1000);
    v1::SimReply reply;
    return FromGrpc(world_->PlaceBall(&ctx, req, &reply), "PlaceBall");
  };
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * rng_.Uniform(); };
  switch (b.kind) {
    case BallPlacement::Kind::kNone: {
      grpc::ClientContext ctx;
      v1::SimReply reply;
      return FromGrpc(world_->RemoveBall(&ctx, {}, &reply), "RemoveBall");
    }
    case BallPlacement::Kind::kAt:
      return place(b.x_mm, b.y_mm);
    case BallPlacement::Kind::kAhead:
    case BallPlacement::Kind::kRandom: {
      AIBO_ASSIGN_OR_RETURN(v1::GroundTruth g, Truth());
      const double heading = g.pose().heading_rad();
      const double cx = g.pose().x_m() * 1000 + 100 * std::cos(heading);
      const double cy = g.pose().y_m() * 1000 + 100 * std::sin(heading);
      for (int attempt = 0; attempt < 200; ++attempt) {
        const double d = uniform(b.min_distance_mm, b.max_distance_mm);
        double bearing;
        if (b.kind == BallPlacement::Kind::kAhead) {
          bearing = heading + g.pose().head_pan_rad() +
                    uniform(b.min_angle_deg, b.max_angle_deg) * kPi / 180;
        } else {
          bearing = uniform(-kPi, kPi);
        }
        const double x = cx + d * std::cos(bearing), y = cy + d * std::sin(bearing);
        const World& w = s_.world;
        if (b.kind == BallPlacement::Kind::kRandom &&
            (x < 80 || y < 80 || x > w.yard_width_mm - 80 || y > w.yard_depth_mm - 80)) {
          continue;
        }
        AIBO_RETURN_IF_ERROR(place(x, y));
        if (!b.hidden) return Status::Ok();
        AIBO_ASSIGN_OR_RETURN(v1::GroundTruth after, Truth());
        if (!after.ball_visible()) return Status::Ok();
      }
      return FailedPreconditionError("ball placement '" + b.name +
                                     "': no position fits in 200 tries");
    }
  }
  return Status::Ok();
}

Status SeedRun::PrepareWorld(const BallPlacement* ball) {
  AIBO_RETURN_IF_ERROR(SetMode("idle"));
  {
    grpc::ClientContext ctx;
    v1::ResetRequest req;
    v1::SimReply reply;
    AIBO_RETURN_IF_ERROR(FromGrpc(world_->Reset(&ctx, req, &reply), "Reset"));
  }
  if (s_.world.quiet_voice_id >= 0) {
    grpc::ClientContext ctx;
    v1::SayRequest req;
    req.set_voice_id(s_.world.quiet_voice_id);
    v1::SimReply reply;
    AIBO_RETURN_IF_ERROR(FromGrpc(world_->Say(&ctx, req, &reply), "Say"));
  }
  if (ball != nullptr && ball->after_actions == 0) {
    AIBO_RETURN_IF_ERROR(PlaceBall(*ball));
  } else {
    AIBO_RETURN_IF_ERROR(PlaceBall(BallPlacement{}));
  }
  // The learner's state must be the world's as it is now: a few fresh frames.
  auto fresh = [&]() -> Status {
    const uint64_t states = states_;
    if (!Pump([&] { return states_ >= states + 3; }, milliseconds(20000))) {
      return UnavailableError("no sensor frames after resetting the world (logs in " +
                              dir_ + ")");
    }
    return Status::Ok();
  };
  AIBO_RETURN_IF_ERROR(fresh());
  // When the robot ended an episode itself, it began the next one at once and
  // may have acted in it before the mode changed; that episode is not the
  // person's to judge, so it is ended with "episode done" (nothing learnt from
  // the ending, memory cleared) and a clean one begins.
  const uint64_t stray = last_episode_;
  if (steps_in_[stray] > 0) {
    AIBO_RETURN_IF_ERROR(SetMode("teach"));
    v1::TeleopRequest r;
    r.mutable_episode_done();
    SendTeleop(r);
    if (!Pump([&] { return ended_.count(stray) > 0; }, milliseconds(10000))) {
      return UnavailableError("episode done did not end episode " +
                              std::to_string(stray));
    }
    AIBO_RETURN_IF_ERROR(SetMode("idle"));
    AIBO_RETURN_IF_ERROR(fresh());
  }
  return Status::Ok();
}

const BallPlacement* SeedRun::ChooseBall(PhaseKind kind, int index) {
  const auto& balls = s_.world.balls;
  if (balls.empty()) return nullptr;
  if (kind == PhaseKind::kTeach) return &balls[index % balls.size()];
  double total = 0;
  for (const auto& b : balls) total += b.weight;
  double r = rng_.Uniform() * total;
  for (const auto& b : balls) {
    if ((r -= b.weight) < 0) return &b;
  }
  return &balls.back();
}

bool SeedRun::AsGiven(bool positive, EpisodeOutcome* out) {
  if (s_.teacher.wrong_feedback > 0 && rng_.Uniform() < s_.teacher.wrong_feedback) {
    out->wrong = true;
    return !positive;
  }
  return positive;
}

uint64_t SeedRun::SendPraiseOrScold(bool positive) {
  v1::TeleopRequest r;
  if (positive)
    r.mutable_praise();
  else
    r.mutable_scold();
  return SendTeleop(r);
}

StatusOr<bool> SeedRun::GiveFeedback(bool positive, uint64_t episode,
                                     uint32_t judged_step, uint64_t judged_state,
                                     EpisodeOutcome* out) {
  positive = AsGiven(positive, out);
  if (s_.teacher.feedback_delay_ms > 0) {
    std::this_thread::sleep_for(milliseconds(s_.teacher.feedback_delay_ms));
  }
  const std::string& channel = s_.teacher.feedback;
  uint64_t seq = 0;
  bool elsewhere = false;  // aibod applied it to another state than the judged one
  if (channel == "teleop") {
    seq = SendPraiseOrScold(positive);
  } else if (channel == "touch") {
    grpc::ClientContext ctx;
    v1::TouchRequest req;
    req.set_where(positive ? v1::TouchRequest::WHERE_HEAD : v1::TouchRequest::WHERE_BACK);
    v1::SimReply reply;
    AIBO_RETURN_IF_ERROR(FromGrpc(world_->Touch(&ctx, req, &reply), "Touch"));
  } else {
    grpc::ClientContext ctx;
    v1::SayRequest req;
    req.set_voice_id(positive ? s_.teacher.praise_voice : s_.teacher.scold_voice);
    v1::SimReply reply;
    AIBO_RETURN_IF_ERROR(FromGrpc(world_->Say(&ctx, req, &reply), "Say"));
  }
  out->feedback = true;
  ++row_.feedback_given;
  if (out->wrong) ++row_.wrong_feedback;
  if (channel == "teleop") {
    // The verdict names the state it judged; a later one means the robot had
    // moved on before the praise arrived.
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (Clock::now() < deadline) {
      std::optional<v1::TeleopUpdate> u = teleop_inbox_.Pop(milliseconds(500));
      // Only aibod's answer to this praise or scolding: a late refusal of an
      // earlier command (one the episode's end overtook) is not about it.
      if (!u || u->seq() != seq) continue;
      if (u->has_rejected()) {
        // The robot ended the episode itself just before the feedback came:
        // there is nothing left to judge, and nothing was learnt from it.
        if (Pump([&] { return ended_.count(episode) > 0; }, milliseconds(2000))) {
          out->feedback = false;
          --row_.feedback_given;
          if (out->wrong) --row_.wrong_feedback;
          out->wrong = false;
          return positive;
        }
        return FailedPreconditionError("aibod refused feedback: " +
                                       u->rejected().message());
      }
      if (u->has_feedback()) {
        elsewhere = u->feedback().state() != judged_state;
        break;
      }
    }
  }
  // A touch or a word is read with the robot's next frame, which in lockstep
  // comes once the held action is released (and so one step late, as it does
  // at any speed when the robot is acting).
  const auto episode_ended = [&] { return ended_.count(episode) > 0; };
  bool ended = false;
  if (channel == "teleop") {
    ended = Pump(episode_ended, milliseconds(10000));
  } else {
    AIBO_ASSIGN_OR_RETURN(ended, PumpStep(episode_ended, milliseconds(10000)));
  }
  if (!ended) {
    return UnavailableError("feedback did not end episode " + std::to_string(episode));
  }
  // Every state of the episode has come in with its end: a later step means
  // the robot had moved on; else a frame within the judged step changed the
  // state the praise reached (a sensor read differently as the robot stood).
  if (elsewhere) {
    out->late = steps_in_[episode] > judged_step;
    out->restated = !out->late;
    ++(out->late ? result_.late_feedback : result_.restated_feedback);
  }
  return positive;
}

Status SeedRun::JudgeEnding(bool positive, uint64_t episode, EpisodeOutcome* out) {
  // The robot has begun the next episode; stop its first action (idle
  // abandons it and drops a queued correction) and hold it still in a mode
  // that takes feedback, so the judgement reaches aibod before that episode
  // has made a step.
  AIBO_RETURN_IF_ERROR(SetMode("idle"));
  AIBO_RETURN_IF_ERROR(SetMode("teach"));
  {
    // A step may have completed before the robot was stopped (a correction
    // queued in combined mode runs first, or the next episode ended at its
    // first step): then the moment has passed, as it would for a person.
    grpc::ClientContext ctx;
    v1::StatusReply st;
    AIBO_RETURN_IF_ERROR(FromGrpc(control_->GetStatus(&ctx, {}, &st), "GetStatus"));
    if (!EndingStillOpen(episode, st.episode(), st.step())) {
      ++result_.endings_missed;
      return Status::Ok();
    }
  }
  const uint64_t seq = SendPraiseOrScold(AsGiven(positive, out));
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < deadline) {
    std::optional<v1::TeleopUpdate> u = teleop_inbox_.Pop(milliseconds(500));
    // A correction sent as the robot ended the episode is refused (no frame
    // yet in the next one); that refusal is not the judgement's answer.
    if (!u || u->seq() != seq) continue;
    if (u->has_feedback() && u->feedback().ending() &&
        u->feedback().episode() == episode) {
      out->feedback = true;
      ++row_.feedback_given;
      if (out->wrong) ++row_.wrong_feedback;
      ++result_.endings_judged;
      out->judged = true;
      return Status::Ok();
    }
    if (u->has_rejected() || u->has_feedback()) {
      return FailedPreconditionError("aibod did not take the judgement of episode " +
                                     std::to_string(episode) +
                                     " as one of its ending: " + u->DebugString());
    }
  }
  return DeadlineExceededError("no answer to the judgement of episode " +
                               std::to_string(episode));
}

Status SeedRun::RemoveEnding(uint64_t episode, uint32_t steps, int action,
                             bool robot_positive, EpisodeOutcome* out) {
  const auto from = steps > 0 ? senses_at_.find({episode, steps - 1}) : senses_at_.end();
  const auto to = senses_at_.find({episode, steps});
  if (from == senses_at_.end() || to == senses_at_.end()) {
    ++result_.endings_unmatched;
    return Status::Ok();
  }
  const EndingKey key{from->second.second, action, to->second.second};
  v1::ListRewardEntriesReply entries;
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    AIBO_RETURN_IF_ERROR(
        FromGrpc(policy_->ListRewardEntries(&ctx, {}, &entries), "ListRewardEntries"));
  }
  const std::optional<uint64_t> id = FindEndingEntry(entries, key, robot_positive);
  if (!id) {
    ++result_.endings_unmatched;
    return Status::Ok();
  }
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  v1::DeleteRewardEntryRequest req;
  req.set_id(*id);
  v1::DeleteRewardEntryReply reply;
  AIBO_RETURN_IF_ERROR(
      FromGrpc(policy_->DeleteRewardEntry(&ctx, req, &reply), "DeleteRewardEntry"));
  ++result_.endings_removed;
  out->removed = true;
  return Status::Ok();
}

StatusOr<EpisodeOutcome> SeedRun::RunEpisode(PhaseKind kind, const BallPlacement* ball) {
  AIBO_RETURN_IF_ERROR(PrepareWorld(ball));
  const uint64_t episode = last_episode_;
  chosen_.clear();
  while (teleop_inbox_.Pop(milliseconds(0))) {
  }
  const bool teach = kind == PhaseKind::kTeach;
  const bool evaluate = kind == PhaseKind::kEvaluate;
  const bool combined = kind == PhaseKind::kCombined;
  AIBO_RETURN_IF_ERROR(SetMode(teach ? "teach" : combined ? "combined" : "online"));
  judge_.StartEpisode();
  EpisodeOutcome out;
  bool correcting = false;  // a person's correction is on its way
  std::string performed;
  uint32_t k = 0;
  for (;;) {
    AIBO_RETURN_IF_ERROR(Cancelled());
    const Senses before = SensesAt(episode, k).value_or(latest_frame_);
    int action = -1;
    bool by_person = teach;
    PolicyChoice choice = PolicyChoice::kUnknown;  // how the policy chose
    bool learner_ended = false;
    if (teach) {
      const int want = judge_.Wanted(before);
      if (want < 0) {
        out.verdict = {Verdict::Kind::kFailure, "no rule says what to teach here"};
        break;
      }
      v1::TeleopRequest r;
      r.set_command(want);
      SendTeleop(r);
      ++out.commands;
      ++row_.teaching_commands;
      std::optional<v1::TeleopUpdate> step;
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
          return FailedPreconditionError("aibod refused the command " + learning::ActionNameForId(want) +
                                         ": " + u->rejected().message());
        }
        if (u->has_step() && u->step().episode() == episode &&
            u->step().step() == k + 1) {
          step = u;
          break;
        }
      }
      if (!step)
        return DeadlineExceededError("taught step did not finish (logs in " + dir_ + ")");
      action = step->step().action().id();
      learner_ended = step->step().episode_ended();
      // The step's reply can overtake the event that says how the episode ended.
      if (learner_ended &&
          !Pump([&] { return ended_.count(episode) > 0; }, milliseconds(5000))) {
        return UnavailableError("no end event for episode " + std::to_string(episode) +
                                " after a taught step ended it");
      }
      if (!Pump([&] { return SensesAt(episode, k + 1).has_value(); },
                milliseconds(5000))) {
        return UnavailableError("no state event for a taught step");
      }
    } else {
      // The robot acts; follow its steps on the event stream.
      AIBO_ASSIGN_OR_RETURN(const bool ok,
                            PumpStep(
                                [&] {
                                  return SensesAt(episode, k + 1).has_value() ||
                                         ended_.count(episode);
                                },
                                kStepTimeout));
      if (!ok) return DeadlineExceededError("the robot stalled (logs in " + dir_ + ")");
      if (!SensesAt(episode, k + 1)) {
        // Ended without a step (cannot happen in online mode; be safe).
        out.verdict = {Verdict::Kind::kFailure, "episode ended without an action"};
        break;
      }
      // The action that led here is the last one chosen before the state.
      while (chosen_.size() > 1) chosen_.pop_front();
      action = chosen_.empty() ? -1 : chosen_.front().action().id();
      by_person =
          !chosen_.empty() && chosen_.front().source() == v1::ACTION_SOURCE_PERSON;
      if (!by_person && !chosen_.empty()) {
        const auto& p = chosen_.front().probabilities();
        const auto at = std::find(s_.actions.begin(), s_.actions.end(), action);
        choice = ClassifyChoice(std::span<const float>(p.data(), p.size()),
                                static_cast<int>(at - s_.actions.begin()));
      }
      chosen_.clear();
      // Right behind the state: the episode's end, or the next action.
      Pump([&] { return ended_.count(episode) > 0 || !chosen_.empty(); },
           milliseconds(1000));
      learner_ended = ended_.count(episode) > 0;
    }
    const Senses after = *SensesAt(episode, k + 1);
    AIBO_ASSIGN_OR_RETURN(v1::GroundTruth truth, Truth());
    // Until the correction runs, the robot's own choices are not held against it.
    const bool tolerated = correcting && !by_person;
    // What the person wanted here (asked only when they judge endings by it).
    const int wanted = s_.teacher.judge_endings ? judge_.Wanted(before) : -1;
    Verdict v = judge_.Step(before, action, after, FactsOf(truth), tolerated);
    const Verdict::Kind step_verdict = v.kind;
    if (by_person) correcting = false;
    performed += (performed.empty() ? "" : " ") + learning::ActionNameForId(action) +
                 (choice == PolicyChoice::kNoPreference ? "?"
                  : choice == PolicyChoice::kExploring  ? "~"
                                                        : "") +
                 (after.count("Pink_Ball") && after.at("Pink_Ball") > 0 ? "*" : "");
    ++k;
    if (learner_ended && !v.done()) {
      v = {Verdict::Kind::kFailure,
           std::string("the robot ended the episode itself (") +
               (ended_[episode] == v1::OUTCOME_SUCCESS ? "a positive" : "a negative") +
               " final state) before the behaviour was complete"};
    }
    if (v.done()) {
      out.verdict = v;
      const v1::Outcome robot = learner_ended ? ended_[episode] : v1::OUTCOME_NONE;
      if (learner_ended && s_.teacher.judge_endings && !evaluate &&
          (robot == v1::OUTCOME_SUCCESS || robot == v1::OUTCOME_FAILURE)) {
        const EndingJudgement say =
            JudgeEndingOf(robot == v1::OUTCOME_SUCCESS, step_verdict,
                          tolerated || (wanted >= 0 && action == wanted));
        if (say != EndingJudgement::kNone) {
          AIBO_RETURN_IF_ERROR(
              JudgeEnding(say == EndingJudgement::kPraise, episode, &out));
        }
      }
      if (learner_ended && s_.teacher.remove_wrong_endings && !evaluate &&
          (robot == v1::OUTCOME_SUCCESS || robot == v1::OUTCOME_FAILURE) &&
          WrongEnding(robot == v1::OUTCOME_SUCCESS, step_verdict, tolerated)) {
        AIBO_RETURN_IF_ERROR(
            RemoveEnding(episode, k, action, robot == v1::OUTCOME_SUCCESS, &out));
      }
      if (!learner_ended) {
        const uint64_t judged = senses_at_[{episode, k}].second;
        // Evaluation only judges; a failed demonstration is the person's own,
        // so neither teaches: both end with "episode done".
        if (evaluate || (teach && v.kind == Verdict::Kind::kFailure)) {
          v1::TeleopRequest r;
          r.mutable_episode_done();
          SendTeleop(r);
          Pump([&] { return ended_.count(episode) > 0; }, milliseconds(5000));
        } else {
          AIBO_RETURN_IF_ERROR(
              GiveFeedback(v.kind == Verdict::Kind::kSuccess, episode, k, judged, &out)
                  .status());
        }
      }
      break;
    }
    if (int say = judge_.TakeSay(); say >= 0) {
      grpc::ClientContext ctx;
      v1::SayRequest req;
      req.set_voice_id(say);
      v1::SimReply reply;
      AIBO_RETURN_IF_ERROR(FromGrpc(world_->Say(&ctx, req, &reply), "Say"));
    }
    if (ball != nullptr && ball->after_actions == static_cast<int>(k)) {
      AIBO_RETURN_IF_ERROR(PlaceBall(*ball));
    }
    if (combined && !correcting && !chosen_.empty() &&
        chosen_.back().source() == v1::ACTION_SOURCE_POLICY) {
      // The person overrides a wrong choice: the right command runs next.
      const int want = judge_.Wanted(after);
      if (want >= 0 && want != chosen_.back().action().id()) {
        v1::TeleopRequest r;
        r.set_command(want);
        SendTeleop(r);
        ++out.commands;
        ++row_.teaching_commands;
        correcting = true;
      }
    }
  }
  AIBO_RETURN_IF_ERROR(SetMode("idle"));
  episode_log_ << "round " << row_.round << " " << PhaseKindName(kind) << " ["
               << (ball != nullptr ? ball->name : std::string("-")) << "] "
               << (out.verdict.kind == Verdict::Kind::kSuccess ? "SUCCESS" : "FAILURE")
               << " (" << out.verdict.reason << ")"
               << (out.feedback ? (out.wrong ? " fb-wrong" : " fb") : "")
               << (out.late ? " late" : "") << (out.restated ? " restated" : "")
               << (out.judged ? " judged" : "") << (out.removed ? " removed" : "") << ": "
               << performed << "\n";
  episode_log_.flush();
  ++row_.episodes;
  if (kind == PhaseKind::kTeach) {
    ++row_.demonstrations;
    if (out.verdict.kind == Verdict::Kind::kSuccess) ++row_.demonstrations_succeeded;
  }
  if (o_.on_episode) o_.on_episode();
  return out;
}

Status SeedRun::Dream(const DreamSettings& d) {
  AIBO_RETURN_IF_ERROR(SetMode("offline"));
  grpc::ClientContext ctx;
  v1::StartDreamingRequest req;
  req.set_sweeps(d.sweeps);
  if (d.rbf) req.set_rbf(*d.rbf);
  if (d.model_replay) req.set_model_replay(*d.model_replay);
  if (d.fading_memory) req.set_fading_memory(*d.fading_memory);
  for (double w : d.rbf_width) req.add_rbf_width(w);
  req.set_threads(1);
  std::unique_ptr<grpc::ClientReader<v1::DreamProgress>> stream =
      control_->StartDreaming(&ctx, req);
  v1::DreamProgress p, last;
  bool done = false;
  while (stream->Read(&p)) {
    last = p;
    if (p.done()) done = true;
  }
  const grpc::Status s = stream->Finish();
  if (!s.ok()) {
    return FailedPreconditionError(
        "dream phase: aibod refused StartDreaming (" +
        std::string(StatusCodeName(static_cast<StatusCode>(s.error_code()))) + ": " +
        s.error_message() +
        "); this aibod cannot dream - rebuild it, or remove the dream phase from the "
        "scenario");
  }
  if (!done)
    return FailedPreconditionError("dream phase: the progress stream ended before done");
  if (last.phase() == "failed") {
    return FailedPreconditionError("dream phase: dreaming failed: " + last.message());
  }
  return SetMode("idle");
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
        if (p.dream && s_.learner_kind != "baseline")
          AIBO_RETURN_IF_ERROR(Dream(ph.dream));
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
    AIBO_RETURN_IF_ERROR(FromGrpc(control_->GetStatus(&ctx, {}, &st), "GetStatus"));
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

}  // namespace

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

Status CheckAibodConfig(const Scenario& s, const std::string& aibod) {
  AIBO_ASSIGN_OR_RETURN(const std::string dir, MakeTempDir("aibo-teacher-check-"));
  struct RemoveDir {
    std::string path;
    ~RemoveDir() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  } remove_dir{dir};
  const std::string config_path = dir + "/aibod.toml", log_path = dir + "/aibod.log";
  AIBO_RETURN_IF_ERROR(WriteFile(config_path, AibodConfig(s, 1)));
  // The printed config goes to the pipe, which is never read: it fits in it.
  AIBO_ASSIGN_OR_RETURN(
      std::unique_ptr<Process> p,
      Process::Start(aibod, {"--config", config_path, "--print-config"}, true, log_path));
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
  if (code == 2)
    return InvalidArgumentError("aibod refuses the scenario's config: " + why);
  return InternalError(aibod + " --print-config failed: " + why);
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
  SeedRun run(options);
  return run.Run();
}

}  // namespace aibo::teacher
