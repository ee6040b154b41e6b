// The RobotLink and Teleop services: the brain's channels to the robot and to
// the person's teleop client.
#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "aibo/v1/policy.grpc.pb.h"
#include "aibo/v1/robot_link.grpc.pb.h"
#include "aibo/v1/teleop.grpc.pb.h"
#include "common/grpc_status.h"
#include "common/mutex.h"
#include "common/thread_annotations.h"
#include "server/brain.h"
#include "server/detail/call_canceller.h"
#include "server/detail/finished.h"
#include "server/detail/service_calls.h"
#include "server/detail/stream.h"
#include "server/detail/stream_limiter.h"
#include "server/event_hub.h"
#include "server/export_stream.h"
#include "server/metrics.h"
#include "server/proto_convert.h"
#include "server/security.h"
#include "server/services.h"
#include "server/store_reader.h"

namespace aibo::server {
namespace {

namespace v1 = aibo::v1;
using detail::Counter;
using detail::OpenSlot;
using detail::StreamLimiter;

// --- RobotLink and Teleop ---

// A bidirectional stream that is one of the brain's channels (the robot link,
// the teleop client): it attaches itself on the strand when it starts, hands
// each message to the brain there, converted, and detaches when it ends.
// `Hooks` names the brain's calls for that channel.
template <typename Request, typename Response, typename Channel, typename Hooks>
class AttachedStream : public detail::BidiStream<Request, Response>, public Channel {
 public:
  // A message larger than `max_message_bytes` (0: any gRPC takes) is refused
  // by Hooks::Oversized and counted in `refused` (may be null).
  // `slot` is its place among the open streams, given back when it goes.
  AttachedStream(Brain* brain, grpc::CallbackServerContext* ctx,
                 detail::QueueLimits limits, size_t max_message_bytes,
                 std::atomic<uint64_t>* refused, StreamLimiter::Slot slot)
      : detail::BidiStream<Request, Response>(std::move(limits), ctx),
        brain_(brain),
        peer_(ctx->peer()),
        max_message_bytes_(max_message_bytes),
        refused_(refused),
        slot_(std::move(slot)) {}
  // Attaches and starts reading; called once the most derived stream is built,
  // since the brain may call its channel methods on the strand at once.
  void Start() {
    brain_->Post([this] {
      Status s = Hooks::Attach(brain_, this);
      if (!s.ok()) this->FinishOnce(ToGrpcStatus(s));
    });
    this->StartReading();
  }
  std::string peer() const override { return peer_; }

 private:
  void OnMessage(Request* message) override {
    const size_t bytes = message->ByteSizeLong();
    if (max_message_bytes_ != 0 && bytes > max_message_bytes_) {
      // Refused here, before the brain copies, parses or publishes any of it.
      if (refused_ != nullptr) refused_->fetch_add(1);
      Hooks::Oversized(this, *message, bytes, max_message_bytes_);
      message->Clear();
      return;
    }
    auto m = std::make_shared<typename Hooks::Message>(FromProto(*message));
    message->Clear();
    brain_->Post([this, m] { Hooks::Deliver(brain_, this, *m); });
  }
  // Through the strand, so that a refusal decided there (a second client) is
  // the status the client sees even when it half-closes at once.
  void OnReadsDone() override {
    brain_->Post([this] { this->FinishOnce(grpc::Status::OK); });
  }
  // A client that does not read loses its channel now (the robot link, the
  // lease), not once its cancelled call has ended.
  void OnDropped() override {
    brain_->Post([this] { Hooks::Detach(brain_, this); });
  }
  void OnStreamDone() override {
    brain_->Post([this] {
      Hooks::Detach(brain_, this);
      delete this;
    });
  }

  Brain* brain_;
  std::string peer_;
  const size_t max_message_bytes_;
  std::atomic<uint64_t>* const refused_;
  StreamLimiter::Slot slot_;
};

// The stream `Stream` for an authorized caller within the stream limits, or
// one refused with why.
// `what` names it in a drop's status; `dropped` counts its drops; messages
// over `max_message_bytes` (0: no limit of its own) are refused and counted
// in aibo_rejected_frames_total.
template <typename Stream, typename Request, typename Response>
grpc::ServerBidiReactor<Request, Response>* OpenAttached(
    const ServiceDeps& d, StreamLimiter* streams, grpc::CallbackServerContext* ctx,
    Role role, std::string what, std::atomic<uint64_t> Metrics::*dropped,
    size_t max_message_bytes) {
  StatusOr<StreamLimiter::Slot> slot = OpenSlot(d, streams, ctx, role);
  if (!slot.ok())
    return new detail::FinishedBidi<Request, Response>(ToGrpcStatus(slot.status()));
  detail::QueueLimits limits;
  limits.max_messages = static_cast<size_t>(d.limits.stream_queue_messages);
  limits.max_bytes = static_cast<size_t>(d.limits.stream_queue_bytes);
  limits.what = std::move(what);
  limits.dropped = Counter(d, dropped);
  auto* stream = new Stream(d.brain, ctx, std::move(limits), max_message_bytes,
                            Counter(d, &Metrics::rejected_frames), std::move(*slot));
  stream->Start();
  return stream;
}

struct RobotHooks {
  using Message = BridgeEvent;
  static Status Attach(Brain* b, RobotChannel* c) { return b->AttachRobot(c); }
  static void Deliver(Brain* b, RobotChannel* c, const BridgeEvent& m) {
    b->OnBridgeMessage(c, m);
  }
  static void Detach(Brain* b, RobotChannel* c) { b->DetachRobot(c); }
  static void Oversized(RobotChannel* c, const v1::BridgeMessage& m, size_t bytes,
                        size_t max) {
    c->Send(RobotCommand{RobotCommand::Rejection{
        StatusCode::kResourceExhausted,
        "frame: " + std::to_string(bytes) + " bytes, more than limits.max_frame_bytes (" +
            std::to_string(max) + ")",
        m.frame().seq()}});
  }
};

class RobotLinkStream final : public AttachedStream<v1::BridgeMessage, v1::RobotCommand,
                                                    RobotChannel, RobotHooks> {
 public:
  using AttachedStream::AttachedStream;
  void Send(const RobotCommand& command) override {
    detail::BidiStream<v1::BridgeMessage, v1::RobotCommand>::Send(ToProto(command));
  }
};

class RobotLinkService final : public v1::RobotLink::CallbackService {
 public:
  RobotLinkService(ServiceDeps d, std::shared_ptr<StreamLimiter> streams)
      : d_(d), streams_(std::move(streams)) {}
  grpc::ServerBidiReactor<v1::BridgeMessage, v1::RobotCommand>* Connect(
      grpc::CallbackServerContext* ctx) override {
    return OpenAttached<RobotLinkStream, v1::BridgeMessage, v1::RobotCommand>(
        d_, streams_.get(), ctx, Role::kRobot, "RobotLink", &Metrics::dropped_robot_links,
        static_cast<size_t>(d_.limits.max_frame_bytes));
  }

 private:
  ServiceDeps d_;
  std::shared_ptr<StreamLimiter> streams_;
};

struct TeleopHooks {
  using Message = TeleopCommand;
  static Status Attach(Brain* b, TeleopChannel* c) { return b->AttachTeleop(c); }
  static void Deliver(Brain* b, TeleopChannel* c, const TeleopCommand& m) {
    b->OnTeleopRequest(c, m);
  }
  static void Detach(Brain* b, TeleopChannel* c) { b->DetachTeleop(c); }
  // Teleop requests are bounded by max_message_bytes only.
  static void Oversized(TeleopChannel*, const v1::TeleopRequest&, size_t, size_t) {}
};

class TeleopStream final : public AttachedStream<v1::TeleopRequest, v1::TeleopUpdate,
                                                 TeleopChannel, TeleopHooks> {
 public:
  using AttachedStream::AttachedStream;
  void Send(const TeleopUpdate& update) override {
    detail::BidiStream<v1::TeleopRequest, v1::TeleopUpdate>::Send(ToProto(update));
  }
  void Close(const Status& status) override { FinishOnce(ToGrpcStatus(status)); }
};

class TeleopService final : public v1::Teleop::CallbackService {
 public:
  TeleopService(ServiceDeps d, std::shared_ptr<StreamLimiter> streams)
      : d_(d), streams_(std::move(streams)) {}
  grpc::ServerBidiReactor<v1::TeleopRequest, v1::TeleopUpdate>* Drive(
      grpc::CallbackServerContext* ctx) override {
    return OpenAttached<TeleopStream, v1::TeleopRequest, v1::TeleopUpdate>(
        d_, streams_.get(), ctx, Role::kOperator, "Teleop", &Metrics::dropped_teleops, 0);
  }

 private:
  ServiceDeps d_;
  std::shared_ptr<StreamLimiter> streams_;
};

}  // namespace

std::unique_ptr<grpc::Service> detail::MakeRobotLinkService(
    const ServiceDeps& deps, std::shared_ptr<StreamLimiter> streams) {
  return std::make_unique<RobotLinkService>(deps, std::move(streams));
}

std::unique_ptr<grpc::Service> detail::MakeTeleopService(
    const ServiceDeps& deps, std::shared_ptr<StreamLimiter> streams) {
  return std::make_unique<TeleopService>(deps, std::move(streams));
}

}  // namespace aibo::server
