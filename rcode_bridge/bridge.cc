#include "rcode_bridge/bridge.h"

#include <grpcpp/grpcpp.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <deque>
#include <optional>
#include <thread>

#include "aibo/v1/robot_link.grpc.pb.h"
#include "clients/common/aibod_channel.h"
#include "common/mutex.h"

namespace aibo::rcode {
namespace {

namespace v1 = aibo::v1;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr char kVoiceFlag[] = "AU_Voice";
constexpr char kVoiceId[] = "AU_Voice_ID";

// What the bridge needs of a robot: RobotClient, or the dry-run printer.
class RobotPort {
 public:
  virtual ~RobotPort() = default;
  virtual Status Connect() = 0;
  virtual void Disconnect() = 0;
  virtual bool connected() const = 0;
  virtual Status Send(std::string_view statement) = 0;
  virtual StatusOr<int> Get(std::string_view var) = 0;
  virtual StatusOr<std::vector<int>> ReadSensors(std::span<const std::string> names) = 0;
  virtual std::vector<RobotEvent> TakeEvents() = 0;
};

class RealRobot final : public RobotPort {
 public:
  explicit RealRobot(RobotClientOptions o) : client_(std::move(o)) {}
  Status Connect() override { return client_.Connect(); }
  void Disconnect() override { client_.Disconnect(); }
  bool connected() const override { return client_.connected(); }
  Status Send(std::string_view s) override { return client_.Send(s); }
  StatusOr<int> Get(std::string_view v) override { return client_.Get(v); }
  StatusOr<std::vector<int>> ReadSensors(std::span<const std::string> n) override {
    return client_.ReadSensors(n);
  }
  std::vector<RobotEvent> TakeEvents() override { return client_.TakeEvents(); }

 private:
  RobotClient client_;
};

// Prints every statement it would send; every read answers 0.
class DryRobot final : public RobotPort {
 public:
  explicit DryRobot(std::ostream* out) : out_(out) {}
  Status Connect() override {
    connected_ = true;
    return Status::Ok();
  }
  void Disconnect() override {
    if (connected_) Print("@DISS");
    connected_ = false;
  }
  bool connected() const override { return connected_; }
  Status Send(std::string_view s) override {
    Print(s);
    return Status::Ok();
  }
  StatusOr<int> Get(std::string_view v) override {
    Print("GET:" + std::string(v));
    return 0;
  }
  StatusOr<std::vector<int>> ReadSensors(std::span<const std::string> names) override {
    for (size_t i = 0; i < names.size(); i += 5) {
      const size_t n = std::min<size_t>(5, names.size() - i);
      std::string fmt, vars;
      for (size_t j = 0; j < n; ++j) {
        fmt += j == 0 ? "%d" : " %d";
        vars += ":" + names[i + j];
      }
      Print("PRINT:\"" + fmt + "\"" + vars);
    }
    return std::vector<int>(names.size(), 0);
  }
  std::vector<RobotEvent> TakeEvents() override { return {}; }

 private:
  void Print(std::string_view s) { *out_ << s << std::endl; }
  std::ostream* out_;
  bool connected_ = false;
};

bool Contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

}  // namespace

std::vector<std::string> DefaultFrameSensors() {
  return {"Distance", "Pink_Ball", "Pink_Ball_D", "Pink_Ball_H", "Pink_Ball_V",
          "Head_Pan", "Head_Tilt", "Brightness",  "Hour"};
}

v1::BridgeMessage BuildFrame(const std::vector<std::string>& names,
                             const std::vector<int>& values, int64_t robot_time_ms,
                             uint64_t seq) {
  v1::BridgeMessage m;
  v1::SensorFrame* f = m.mutable_frame();
  for (size_t i = 0; i < names.size() && i < values.size(); ++i) {
    v1::SensorValue* v = f->add_values();
    v->set_name(names[i]);
    v->set_raw(values[i]);
  }
  f->set_robot_time_ms(robot_time_ms);
  f->set_seq(seq);
  return m;
}

std::vector<v1::BridgeMessage> BuildFeedback(const ActionMap& map,
                                             const std::vector<std::string>& names,
                                             const std::vector<int>& values,
                                             int64_t robot_time_ms) {
  std::vector<v1::BridgeMessage> out;
  std::optional<int> voice_flag, voice_id;
  for (size_t i = 0; i < names.size() && i < values.size(); ++i) {
    if (names[i] == kVoiceFlag) voice_flag = values[i];
    if (names[i] == kVoiceId) voice_id = values[i];
    if (values[i] != 1) continue;
    const Feedback f = map.FeedbackFor(TouchEvent{names[i]});
    if (f == Feedback::kNone) continue;
    v1::BridgeMessage m;
    m.mutable_touch()->set_sensor(f == Feedback::kPraise ? v1::TouchEvent::SENSOR_HEAD
                                                         : v1::TouchEvent::SENSOR_BACK);
    m.mutable_touch()->set_robot_time_ms(robot_time_ms);
    out.push_back(std::move(m));
  }
  if (voice_flag == 1 && voice_id.has_value() &&
      map.FeedbackFor(VoiceEvent{*voice_id}) != Feedback::kNone) {
    v1::BridgeMessage m;
    m.mutable_voice()->set_voice_id(*voice_id);
    m.mutable_voice()->set_robot_time_ms(robot_time_ms);
    out.push_back(std::move(m));
  }
  return out;
}

class Bridge::Impl {
 public:
  Impl(BridgeOptions o, ActionMap map, Backoff robot_backoff, Backoff aibod_backoff)
      : options_(std::move(o)),
        map_(std::move(map)),
        robot_backoff_(robot_backoff),
        aibod_backoff_(aibod_backoff),
        started_(Clock::now()) {
    if (options_.dry_run) {
      robot_ = std::make_unique<DryRobot>(options_.dry_run_out);
    } else {
      robot_ = std::make_unique<RealRobot>(options_.robot);
    }
    names_ = options_.sensors.empty() ? DefaultFrameSensors() : options_.sensors;
    for (const std::string& t : map_.TouchSensors()) {
      if (!Contains(names_, t)) names_.push_back(t);
    }
    for (const char* v : {kVoiceFlag, kVoiceId}) {
      if (!Contains(names_, v)) names_.push_back(v);
    }
    // gRPC's own reconnect backoff would grow to 2 min; held to the
    // bridge's, an aibod that is back is linked within max_delay.
    channel_ =
        clients::MakeAibodChannel(options_.aibod, options_.aibod_backoff.initial_delay,
                                  options_.aibod_backoff.max_delay);
    stub_ = v1::RobotLink::NewStub(channel_);
  }
  ~Impl() { CloseLink(); }

  Status Run();
  void Shutdown() {
    MutexLock lock(&mu_);
    stopping_ = true;
    if (link_ != nullptr) link_->ctx.TryCancel();
    cv_.SignalAll();
  }
  BridgeStats stats() const {
    MutexLock lock(&mu_);
    return stats_;
  }
  const std::vector<std::string>& read_names() const { return names_; }

 private:
  // One RobotLink stream; its reader thread queues commands.
  struct Link {
    grpc::ClientContext ctx;
    std::unique_ptr<grpc::ClientReaderWriter<v1::BridgeMessage, v1::RobotCommand>> stream;
    std::thread reader;
    Clock::time_point opened;
  };

  bool stopping() {
    MutexLock lock(&mu_);
    return stopping_;
  }
  // Sleeps up to d; false when stopping.
  bool Sleep(milliseconds d) {
    MutexLock lock(&mu_);
    cv_.WaitFor(&mu_, d, [this]() REQUIRES(mu_) { return stopping_; });
    return !stopping_;
  }
  int64_t NowMs() const {
    return std::chrono::duration_cast<milliseconds>(Clock::now() - started_).count();
  }

  void OpenLink();
  void CloseLink();
  bool LinkUp() {
    MutexLock lock(&mu_);
    return link_ != nullptr && link_up_;
  }
  // On the loop thread, which alone replaces link_ (others only cancel it).
  void Write(const v1::BridgeMessage& m) {
    Link* link;
    {
      MutexLock lock(&mu_);
      link = link_.get();
    }
    if (link == nullptr) return;
    if (!link->stream->Write(m)) {
      MutexLock lock(&mu_);
      link_up_ = false;
    }
  }
  // The next command, waiting until `until` at most.
  std::optional<v1::RobotCommand> NextCommand(Clock::time_point until) {
    MutexLock lock(&mu_);
    cv_.WaitUntil(&mu_, until, [this]() REQUIRES(mu_) {
      return stopping_ || !commands_.empty() || !link_up_;
    });
    if (commands_.empty()) return std::nullopt;
    v1::RobotCommand c = std::move(commands_.front());
    commands_.pop_front();
    return c;
  }
  // A Stop queued while an action runs (other commands stay queued).
  std::optional<v1::Stop> TakeStop() {
    MutexLock lock(&mu_);
    for (auto it = commands_.begin(); it != commands_.end(); ++it) {
      if (it->has_stop()) {
        v1::Stop s = it->stop();
        commands_.erase(it);
        return s;
      }
    }
    return std::nullopt;
  }

  bool EnsureRobot();
  void RobotLost(const std::string& reason);
  void SendFrame();
  void Execute(const v1::ActionCommand& command);
  void Finished(uint64_t id, bool ok, const std::string& error);
  void LogEvents();
  void Count(uint64_t BridgeStats::*field) {
    MutexLock lock(&mu_);
    ++(stats_.*field);
  }

  BridgeOptions options_;
  ActionMap map_;
  Backoff robot_backoff_, aibod_backoff_;
  Clock::time_point started_;
  std::unique_ptr<RobotPort> robot_;
  std::vector<std::string> names_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::RobotLink::Stub> stub_;

  bool robot_lost_ = false;  // RobotLost told (or to be told) to aibod
  std::string lost_reason_;
  uint64_t seq_ = 0;

  mutable Mutex mu_;
  CondVar cv_;
  bool stopping_ GUARDED_BY(mu_) = false;
  std::unique_ptr<Link> link_ GUARDED_BY(mu_);  // for TryCancel
  bool link_up_ GUARDED_BY(mu_) = false;
  std::deque<v1::RobotCommand> commands_ GUARDED_BY(mu_);
  BridgeStats stats_ GUARDED_BY(mu_);
};

void Bridge::Impl::OpenLink() {
  auto link = std::make_unique<Link>();
  options_.aibod.Authorize(&link->ctx);
  link->stream = stub_->Connect(&link->ctx);
  link->opened = Clock::now();
  Link* raw = link.get();
  {
    MutexLock lock(&mu_);
    commands_.clear();
    link_up_ = true;
    link_ = std::move(link);
    ++stats_.aibod_links;
    if (stopping_) link_->ctx.TryCancel();
  }
  raw->reader = std::thread([this, raw] {
    v1::RobotCommand c;
    while (raw->stream->Read(&c)) {
      if (c.has_rejection()) {
        spdlog::warn("aibod refused frame {}: {}", c.rejection().frame_seq(),
                     c.rejection().message());
        continue;
      }
      MutexLock lock(&mu_);
      commands_.push_back(std::move(c));
      cv_.SignalAll();
    }
    MutexLock lock(&mu_);
    link_up_ = false;
    cv_.SignalAll();
  });
  spdlog::info("linking to aibod at {}", options_.aibod.address());
  if (robot_lost_) {
    v1::BridgeMessage m;
    m.mutable_lost()->set_reason(lost_reason_);
    Write(m);
  }
}

void Bridge::Impl::CloseLink() {
  std::unique_ptr<Link> link;
  {
    MutexLock lock(&mu_);
    link = std::move(link_);
    link_up_ = false;
  }
  if (link == nullptr) return;
  link->stream->WritesDone();
  link->ctx.TryCancel();
  link->reader.join();
  const grpc::Status s = link->stream->Finish();
  if (!s.ok() && s.error_code() != grpc::StatusCode::CANCELLED) {
    const std::string advice = options_.aibod.Advice(s);
    spdlog::warn("aibod link ended: {} {}{}", static_cast<int>(s.error_code()),
                 s.error_message(), advice.empty() ? "" : " (" + advice + ")");
  }
  if (Clock::now() - link->opened > std::chrono::seconds(1)) aibod_backoff_.Reset();
}

void Bridge::Impl::RobotLost(const std::string& reason) {
  robot_->Disconnect();
  if (robot_lost_) return;
  spdlog::warn("robot lost: {}", reason);
  robot_lost_ = true;
  lost_reason_ = reason;
  Count(&BridgeStats::robot_lost);
  v1::BridgeMessage m;
  m.mutable_lost()->set_reason(reason);
  Write(m);
}

bool Bridge::Impl::EnsureRobot() {
  if (robot_->connected()) return true;
  Status s = robot_->Connect();
  if (s.ok()) s = robot_->Send("SET:AutoReset:1");
  if (s.ok()) s = robot_->Send("CLR:SENSORS");
  if (!s.ok()) {
    RobotLost(s.message());
    return false;
  }
  robot_backoff_.Reset();
  spdlog::info("robot connected");
  if (robot_lost_) {
    robot_lost_ = false;
    Count(&BridgeStats::robot_back);
    v1::BridgeMessage m;
    m.mutable_back();
    Write(m);
  }
  return true;
}

void Bridge::Impl::LogEvents() {
  for (const RobotEvent& e : robot_->TakeEvents()) {
    if (e.kind == RobotEvent::Kind::kError) {
      spdlog::warn("robot: {}", e.text);
    } else {
      spdlog::debug("robot: {}", e.text);
    }
  }
}

void Bridge::Impl::SendFrame() {
  StatusOr<std::vector<int>> values = robot_->ReadSensors(names_);
  const int64_t t = NowMs();
  if (!values.ok()) {
    if (values.status().code() == StatusCode::kUnavailable) {
      RobotLost(values.status().message());
    } else {
      spdlog::warn("sensor read failed: {}", values.status().ToString());
    }
    return;
  }
  Write(BuildFrame(names_, *values, t, ++seq_));
  Count(&BridgeStats::frames_sent);
  for (const v1::BridgeMessage& m : BuildFeedback(map_, names_, *values, t)) {
    spdlog::info("feedback: {}", m.ShortDebugString());
    Write(m);
  }
  LogEvents();
}

void Bridge::Impl::Finished(uint64_t id, bool ok, const std::string& error) {
  Count(ok ? &BridgeStats::actions_done : &BridgeStats::actions_failed);
  v1::BridgeMessage m;
  m.mutable_finished()->set_command_id(id);
  m.mutable_finished()->set_ok(ok);
  if (!ok) m.mutable_finished()->set_error(error);
  Write(m);
}

void Bridge::Impl::Execute(const v1::ActionCommand& command) {
  const uint64_t id = command.command_id();
  StatusOr<learning::ActionId> action = learning::ActionFromInt(command.action().id());
  if (!action.ok()) {
    Finished(id, false, action.status().message());
    return;
  }
  if (robot_lost_ || !robot_->connected()) {
    Finished(id, false, "robot lost: " + lost_reason_);
    return;
  }
  const std::optional<std::string>& statement = map_.CommandFor(*action);
  spdlog::debug("command {}: {} -> {}", id, learning::ActionName(*action),
                statement.value_or("(nothing)"));
  if (!statement.has_value()) {
    Finished(id, true, "");
    SendFrame();
    return;
  }
  Status s = robot_->Send(*statement);
  milliseconds timeout = options_.action_timeout;
  if (command.timeout_ms() > 0)
    timeout = std::min(timeout, milliseconds(command.timeout_ms()));
  const auto deadline = Clock::now() + timeout;
  while (s.ok()) {
    StatusOr<int> wait = robot_->Get("Wait");
    if (!wait.ok()) {
      s = wait.status();
      break;
    }
    if (*wait == 0) break;
    if (std::optional<v1::Stop> stop = TakeStop()) {
      spdlog::info("stop during command {}: {}", id, stop->reason());
      s = robot_->Send("STOP");
      if (s.ok()) s = CancelledError("stopped: " + stop->reason());
      break;
    }
    if (Clock::now() >= deadline) {
      s = DeadlineExceededError("not finished within " + std::to_string(timeout.count()) +
                                " ms");
      (void)robot_->Send("STOP");
      break;
    }
    if (!Sleep(options_.robot.wait_poll_interval)) {
      s = CancelledError("bridge shutting down");
      break;
    }
  }
  if (s.code() == StatusCode::kUnavailable) {
    RobotLost(s.message());
    Finished(id, false, "robot lost: " + s.message());
    return;
  }
  Finished(id, s.ok(), s.message());
  SendFrame();
}

Status Bridge::Impl::Run() {
  auto next_frame = Clock::now();
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / options_.frame_rate));
  while (!stopping()) {
    if (!LinkUp()) {
      CloseLink();
      if (stopping()) break;
      OpenLink();
    }
    if (!EnsureRobot()) {
      // Commands meanwhile cannot be done; aibod knows the robot is lost.
      while (std::optional<v1::RobotCommand> c = NextCommand(Clock::now())) {
        if (c->has_action()) Finished(c->action().command_id(), false, "robot lost");
      }
      if (!Sleep(robot_backoff_.NextDelay())) break;
      continue;
    }
    std::optional<v1::RobotCommand> c = NextCommand(next_frame);
    if (!LinkUp()) {
      const milliseconds d = aibod_backoff_.NextDelay();
      spdlog::warn("aibod link down; retrying in {} ms", d.count());
      CloseLink();
      // Waiting on the channel, not sleeping, lets the reconnection finish
      // (clients/common/aibod_channel.h).
      if (!clients::WaitToRetry(*channel_, d, [this] { return stopping(); })) break;
      continue;
    }
    if (c.has_value() && c->has_action()) {
      Execute(c->action());
      next_frame = Clock::now() + period;
    } else if (c.has_value() && c->has_stop()) {
      spdlog::info("stop: {}", c->stop().reason());
      if (Status s = robot_->Send("STOP"); s.code() == StatusCode::kUnavailable) {
        RobotLost(s.message());
      }
    } else if (!c.has_value() && Clock::now() >= next_frame) {
      SendFrame();
      next_frame = Clock::now() + period;
    }
  }
  CloseLink();
  robot_->Disconnect();
  return Status::Ok();
}

StatusOr<std::unique_ptr<Bridge>> Bridge::Create(BridgeOptions options, ActionMap map) {
  if (!(options.frame_rate > 0)) return InvalidArgumentError("frame_rate must be > 0");
  if (options.action_timeout.count() <= 0)
    return InvalidArgumentError("action_timeout must be > 0");
  if (options.dry_run && options.dry_run_out == nullptr)
    return InvalidArgumentError("dry_run needs dry_run_out");
  StatusOr<Backoff> rb = Backoff::Create(options.robot_backoff);
  if (!rb.ok()) return rb.status().WithContext("robot_backoff");
  StatusOr<Backoff> ab = Backoff::Create(options.aibod_backoff);
  if (!ab.ok()) return ab.status().WithContext("aibod_backoff");
  for (const std::string& n : options.sensors) {
    if (n.empty() || n.size() > 100)
      return InvalidArgumentError("bad sensor name '" + n + "'");
  }
  auto impl = std::make_unique<Impl>(std::move(options), std::move(map), *rb, *ab);
  return std::unique_ptr<Bridge>(new Bridge(std::move(impl)));
}

Bridge::Bridge(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Bridge::~Bridge() = default;
Status Bridge::Run() { return impl_->Run(); }
void Bridge::Shutdown() { impl_->Shutdown(); }
BridgeStats Bridge::stats() const { return impl_->stats(); }
const std::vector<std::string>& Bridge::read_names() const { return impl_->read_names(); }

}  // namespace aibo::rcode
