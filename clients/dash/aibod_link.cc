#include "clients/dash/aibod_link.h"

#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <thread>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "aibo/v1/policy.grpc.pb.h"
#include "aibo/v1/sim.grpc.pb.h"
#include "clients/common/aibod_channel.h"
#include "common/grpc_status.h"
#include "common/mutex.h"

namespace aibo::dash {
namespace {

namespace v1 = aibo::v1;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

std::string ToJson(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions o;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  std::string out;
  if (!google::protobuf::util::MessageToJsonString(m, &out, o).ok()) return "null";
  return out;
}

// Come back quickly when aibod or aibo-sim restarts: gRPC's own backoff
// would grow to 2 min (clients/common/aibod_channel.h).
std::shared_ptr<grpc::Channel> MakeChannel(const clients::Connection& connection) {
  return clients::MakeAibodChannel(connection, milliseconds(200), milliseconds(2000));
}

int64_t NowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

struct AibodLink::Impl {
  AibodLinkOptions options;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Control::Stub> control;
  std::unique_ptr<v1::Policy::Stub> policy;
  std::unique_ptr<v1::Events::Stub> events;
  std::unique_ptr<v1::SimWorld::Stub> sim;

  Mutex mu;
  CondVar cv;
  bool stop GUARDED_BY(mu) = false;
  bool want_policy GUARDED_BY(mu) = false;
  bool want_episodes GUARDED_BY(mu) = false;
  bool want_params GUARDED_BY(mu) = false;
  bool want_status GUARDED_BY(mu) = false;
  grpc::ClientContext* subscription GUARDED_BY(mu) = nullptr;

  std::thread events_thread, poll_thread, sim_thread;
  bool started = false;

  void Want(bool Impl::*flag) {
    MutexLock lock(&mu);
    this->*flag = true;
    cv.SignalAll();
  }
  bool Stopping() {
    MutexLock lock(&mu);
    return stop;
  }
  // Sleeps up to `d`; false when stopping.
  bool Sleep(Clock::duration d) {
    MutexLock lock(&mu);
    return !cv.WaitFor(&mu, d, [this]() REQUIRES(mu) { return stop; });
  }
  void AddToken(grpc::ClientContext* ctx) const { options.aibod.Authorize(ctx); }

  void SetLink(bool connected, const std::string& error, milliseconds retry,
               int attempt) {
    nlohmann::json j = {{"connected", connected}, {"address", options.aibod.address()},
                        {"error", error},         {"retry_in_ms", retry.count()},
                        {"attempt", attempt},     {"time_us", NowMicros()}};
    options.model->Set("link", j.dump());
  }

  void HandleEvent(const v1::Event& e) {
    DashModel* m = options.model;
    std::string json = ToJson(e);
    switch (e.kind_case()) {
      case v1::Event::kFrame:
        m->Set("frame", std::move(json));
        break;
      case v1::Event::kState:
        m->Set("state", std::move(json));
        Want(&Impl::want_policy);
        break;
      case v1::Event::kAction:
        m->Set("action", std::move(json));
        Want(&Impl::want_policy);
        break;
      case v1::Event::kReward:
        m->Append("rewards", std::move(json));
        break;
      case v1::Event::kMode:
        m->Set("mode_change", std::move(json));
        {
          MutexLock lock(&mu);
          want_status = want_params = want_policy = true;
          cv.SignalAll();
        }
        break;
      case v1::Event::kEpisodeEnd:
        m->Set("episode_end", std::move(json));
        Want(&Impl::want_episodes);
        break;
      case v1::Event::kDreaming:
        m->Set("dreaming", std::move(json));
        if (e.dreaming().done()) Want(&Impl::want_policy);
        break;
      case v1::Event::kFault:
        m->Append("faults", std::move(json));
        break;
      case v1::Event::kAmbiguity:
        m->Append("ambiguities", std::move(json));
        break;
      case v1::Event::kLink:
        m->Set("robot_link", std::move(json));
        Want(&Impl::want_status);
        break;
      default:
        break;
    }
  }

  // One Events.Subscribe stream at a time; reconnects with doubling backoff.
  void EventsLoop() {
    milliseconds backoff = options.backoff_initial;
    int attempt = 0;
    while (!Stopping()) {
      ++attempt;
      grpc::ClientContext ctx;
      AddToken(&ctx);
      {
        MutexLock lock(&mu);
        if (stop) return;
        subscription = &ctx;
      }
      v1::SubscribeRequest request;
      auto reader = events->Subscribe(&ctx, request);
      bool connected = false;
      // Returns once aibod answered or the call failed; a ready channel then
      // means the stream is open.
      reader->WaitForInitialMetadata();
      if (channel->GetState(false) == GRPC_CHANNEL_READY) {
        connected = true;
        backoff = options.backoff_initial;
        attempt = 0;
        SetLink(true, "", milliseconds(0), 0);
        {
          MutexLock lock(&mu);
          want_status = want_params = want_policy = want_episodes = true;
          cv.SignalAll();
        }
        v1::Event e;
        while (reader->Read(&e)) HandleEvent(e);
      }
      const grpc::Status s = reader->Finish();
      {
        MutexLock lock(&mu);
        subscription = nullptr;
        if (stop) return;
      }
      std::string error = s.ok() ? "aibod ended the event stream" : s.error_message();
      if (const std::string advice = options.aibod.Advice(s); !advice.empty()) {
        error += " (" + advice + ")";
      }
      if (connected) error = "lost aibod: " + error;
      SetLink(false, error, backoff, attempt);
      // Waiting on the channel, not sleeping, lets the reconnection finish.
      if (!clients::WaitToRetry(*channel, backoff, [this] { return Stopping(); })) return;
      backoff = std::min(backoff * 2, options.backoff_max);
    }
  }

  void PollStatus() {
    grpc::ClientContext ctx;
    AddToken(&ctx);
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
    v1::StatusReply reply;
    if (control->GetStatus(&ctx, {}, &reply).ok())
      options.model->Set("status", ToJson(reply));
  }
  void PollParams() {
    grpc::ClientContext ctx;
    AddToken(&ctx);
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
    v1::LearnerParams reply;
    if (control->GetParams(&ctx, {}, &reply).ok())
      options.model->Set("params", ToJson(reply));
  }
  void PollPolicy() {
    grpc::ClientContext ctx;
    AddToken(&ctx);
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
    v1::PolicyAnswer reply;
    const grpc::Status s = policy->Query(&ctx, {}, &reply);
    // "policy" stays the last answer; "policy_status" says whether it is
    // for the state the robot is in now (e.g. not between episodes).
    std::string status =
        nlohmann::json{{"current", s.ok()}, {"error", s.error_message()}}.dump();
    if (s.ok()) options.model->Set("policy", ToJson(reply));
    if (status != last_policy_status) {
      last_policy_status = status;
      options.model->Set("policy_status", std::move(status));
    }
  }
  std::string last_policy_status;  // only the poll thread uses it
  void PollEpisodes() {
    grpc::ClientContext ctx;
    AddToken(&ctx);
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    v1::ListEpisodesReply reply;
    if (!policy->ListEpisodes(&ctx, {}, &reply).ok()) return;
    auto* list = reply.mutable_episodes();
    const int excess = list->size() - static_cast<int>(options.episodes_kept);
    if (excess > 0) list->DeleteSubrange(0, excess);
    options.model->Set("episodes", ToJson(reply));
  }

  void PollLoop() {
    Clock::time_point next_status = Clock::now();
    for (;;) {
      bool policy_now = false, episodes_now = false, params_now = false,
           status_now = false;
      {
        MutexLock lock(&mu);
        cv.WaitUntil(&mu, next_status, [this]() REQUIRES(mu) {
          return stop || want_policy || want_episodes || want_params || want_status;
        });
        if (stop) return;
        policy_now = std::exchange(want_policy, false);
        episodes_now = std::exchange(want_episodes, false);
        params_now = std::exchange(want_params, false);
        status_now = std::exchange(want_status, false) || Clock::now() >= next_status;
      }
      // The policy first: it is what a page waits for after an action.
      if (policy_now) PollPolicy();
      if (status_now) {
        PollStatus();
        next_status = Clock::now() + options.status_interval;
      }
      if (params_now) PollParams();
      if (episodes_now) PollEpisodes();
    }
  }

  void SimLoop() {
    std::string last;
    while (!Stopping()) {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(1));
      v1::GroundTruth truth;
      const grpc::Status s = sim->GetGroundTruth(&ctx, {}, &truth);
      std::string json = "{\"address\":" + JsonQuote(options.sim_address) +
                         ",\"width_m\":" + std::to_string(options.yard_width_m) +
                         ",\"depth_m\":" + std::to_string(options.yard_depth_m);
      if (s.ok()) {
        json += ",\"connected\":true,\"truth\":" + ToJson(truth) + "}";
      } else {
        json += ",\"connected\":false,\"error\":" + JsonQuote(s.error_message()) + "}";
      }
      if (json != last) {
        last = json;
        options.model->Set("yard", std::move(json));
      }
      if (!Sleep(options.sim_interval)) return;
    }
  }
};

AibodLink::AibodLink(AibodLinkOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->channel = MakeChannel(impl_->options.aibod);
  impl_->control = v1::Control::NewStub(impl_->channel);
  impl_->policy = v1::Policy::NewStub(impl_->channel);
  impl_->events = v1::Events::NewStub(impl_->channel);
  if (!impl_->options.sim_address.empty()) {
    impl_->sim = v1::SimWorld::NewStub(
        MakeChannel(clients::Connection(impl_->options.sim_address)));
  }
}

AibodLink::~AibodLink() { Stop(); }

void AibodLink::Start() {
  if (impl_->started) return;
  impl_->started = true;
  impl_->SetLink(false, "connecting", milliseconds(0), 0);
  impl_->events_thread = std::thread([this] { impl_->EventsLoop(); });
  impl_->poll_thread = std::thread([this] { impl_->PollLoop(); });
  if (impl_->sim) impl_->sim_thread = std::thread([this] { impl_->SimLoop(); });
}

void AibodLink::Stop() {
  {
    MutexLock lock(&impl_->mu);
    if (impl_->stop) return;
    impl_->stop = true;
    if (impl_->subscription) impl_->subscription->TryCancel();
    impl_->cv.SignalAll();
  }
  for (std::thread* t :
       {&impl_->events_thread, &impl_->poll_thread, &impl_->sim_thread}) {
    if (t->joinable()) t->join();
  }
}

StatusOr<std::string> AibodLink::SetMode(const std::string& mode,
                                         const std::string& authorization) {
  for (const char c : authorization) {
    if (c < 0x20 || c > 0x7e) {
      return InvalidArgumentError(
          "the Authorization header holds a character a token cannot have");
    }
  }
  grpc::ClientContext ctx;
  if (!authorization.empty()) ctx.AddMetadata("authorization", authorization);
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::SetModeRequest request;
  request.set_mode(mode);
  v1::ModeReply reply;
  const grpc::Status s = impl_->control->SetMode(&ctx, request, &reply);
  if (!s.ok()) return FromGrpcStatus(s);
  impl_->Want(&Impl::want_status);
  return ToJson(reply);
}

}  // namespace aibo::dash
