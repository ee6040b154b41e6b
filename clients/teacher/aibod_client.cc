// The aibod client: the seed's gRPC calls to aibod (Control, Teleop, Events,
// Policy), its event stream and the teleop stream with its heartbeat.
#include <algorithm>
#include <thread>

#include "clients/common/aibod_channel.h"
#include "clients/teacher/detail/seed_run.h"
#include "common/grpc_status.h"

namespace aibo::teacher::detail {
namespace {

constexpr auto kStartTimeout = std::chrono::seconds(60);

Senses ToSenses(const v1::SensorFrame& f) {
  Senses s;
  for (const auto& v : f.values()) {
    if (v.value_case() == v1::SensorValue::kRaw)
      s[v.name()] = static_cast<double>(v.raw());
    if (v.value_case() == v1::SensorValue::kReal) s[v.name()] = v.real();
  }
  return s;
}

}  // namespace

Status SeedRun::Cancelled() const {
  if (o_.cancel != nullptr && o_.cancel->load()) return CancelledError("run cancelled");
  return Status::Ok();
}

Status SeedRun::Connect() {
  // The seed's own aibod, on loopback, through the clients' factory so that
  // the teacher speaks to aibod as every other client does.
  clients::ConnectionOptions to_aibod;
  to_aibod.addr = aibod_addr_;
  to_aibod.addr_source = "the seed's aibod";
  StatusOr<clients::Connection> aibod = clients::Connection::Open(std::move(to_aibod));
  AIBO_RETURN_IF_ERROR(aibod.status());
  auto channel = aibod->NewChannel();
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
    return FromGrpcStatus(serving, "GetStatus")
        .WithContext("aibod (logs in " + dir_ + ")");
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
  AIBO_RETURN_IF_ERROR(FromGrpcStatus(control_->GetStatus(&ctx, {}, &st), "GetStatus"));
  if (!st.robot_linked()) return UnavailableError("aibod reports no robot link");
  return Status::Ok();
}

uint64_t SeedRun::SendTeleop(v1::TeleopRequest r) {
  MutexLock lock(&teleop_mu_);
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
  return FromGrpcStatus(control_->SetMode(&ctx, req, &reply), "SetMode " + mode);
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
    // Only an aibod built without dreaming lacks the call; otherwise it says
    // what it refused (aibo-teacher check asks it about every phase first).
    const std::string why = s.error_code() == grpc::StatusCode::UNIMPLEMENTED
                                ? "; this aibod cannot dream - rebuild it, or remove "
                                  "the dream phase from the scenario"
                                : "";
    return FailedPreconditionError(
        "aibod refused StartDreaming: " + FromGrpcStatus(s).ToString() + why);
  }
  if (!done)
    return FailedPreconditionError("the dream's progress stream ended before done");
  if (last.phase() == "failed") {
    return FailedPreconditionError("dreaming failed: " + last.message());
  }
  return SetMode("idle");
}

}  // namespace aibo::teacher::detail
