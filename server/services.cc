#include "server/services.h"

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
#include "server/detail/stream.h"
#include "server/detail/stream_limiter.h"
#include "server/event_hub.h"
#include "server/export_stream.h"
#include "server/metrics.h"
#include "server/proto_convert.h"
#include "server/security.h"
#include "server/store_reader.h"

namespace aibo::server {
namespace {

namespace v1 = aibo::v1;
using detail::StreamLimiter;

// The call's "authorization" metadata value; empty when it has none.
std::string_view AuthorizationOf(grpc::CallbackServerContext* ctx) {
  const auto& md = ctx->client_metadata();
  const auto it = md.find("authorization");
  if (it == md.end()) return {};
  return std::string_view(it->second.data(), it->second.size());
}

Status Authorize(const ServiceDeps& d, grpc::CallbackServerContext* ctx, Role role) {
  return d.auth->Check(AuthorizationOf(ctx), role);
}

// The caller's place among the open long-lived streams: authorized and
// within the limits, or the status to refuse the call with (counted).
StatusOr<StreamLimiter::Slot> OpenSlot(const ServiceDeps& d, StreamLimiter* streams,
                                       grpc::CallbackServerContext* ctx, Role role) {
  AIBO_RETURN_IF_ERROR(Authorize(d, ctx, role));
  StatusOr<StreamLimiter::Slot> slot = streams->Acquire(ctx->peer());
  if (!slot.ok() && d.metrics != nullptr) d.metrics->refused_streams.fetch_add(1);
  return slot;
}

// A counter of d's metrics, or null when nothing is counted.
std::atomic<uint64_t>* Counter(const ServiceDeps& d,
                               std::atomic<uint64_t> Metrics::*field) {
  return d.metrics == nullptr ? nullptr : &(d.metrics->*field);
}

// Runs `body` on the brain's strand and finishes the unary call with its Status.
template <typename Body>
grpc::ServerUnaryReactor* OnStrand(const ServiceDeps& d, grpc::CallbackServerContext* ctx,
                                   Role role, Body body) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  Status auth = Authorize(d, ctx, role);
  if (!auth.ok()) {
    reactor->Finish(ToGrpcStatus(auth));
    return reactor;
  }
  d.brain->Post([reactor, body = std::move(body)]() mutable {
    reactor->Finish(ToGrpcStatus(body()));
  });
  return reactor;
}

// Like OnStrand, but `body` gets the call's completion: it finishes the call
// later (once the store committed what the call changed), exactly once.
using Done = std::function<void(const Status&)>;
template <typename Body>
grpc::ServerUnaryReactor* OnStrandDeferred(const ServiceDeps& d,
                                           grpc::CallbackServerContext* ctx, Role role,
                                           Body body) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  Status auth = Authorize(d, ctx, role);
  if (!auth.ok()) {
    reactor->Finish(ToGrpcStatus(auth));
    return reactor;
  }
  d.brain->Post([reactor, body = std::move(body)]() mutable {
    body(Done([reactor](const Status& s) { reactor->Finish(ToGrpcStatus(s)); }));
  });
  return reactor;
}

// Runs a viewer's read of the store off the strand: `take` runs on the strand
// and returns what reads (a function that keeps the store alive), then
// `read(taken)` runs on a reader thread and its Status finishes the call. The
// brain only hands a pointer over, and gRPC's threads never wait for a read.
template <typename Take, typename Read>
grpc::ServerUnaryReactor* OffStrand(const ServiceDeps& d, StoreReader* reader,
                                    grpc::CallbackServerContext* ctx, Role role,
                                    Take take, Read read) {
  return OnStrandDeferred(d, ctx, role, [reader, take, read](Done done) {
    Status queued = reader->Post([taken = take(), read, done] { done(read(taken)); });
    if (!queued.ok()) done(queued);
  });
}

void FillEpisode(const StoredEpisode& e, v1::EpisodeSummary* out) {
  out->set_id(e.id);
  out->set_steps(static_cast<uint32_t>(e.transitions));
  out->set_outcome(static_cast<v1::Outcome>(e.outcome));
  out->set_finished(e.finished);
  out->set_mode(e.mode);
  out->set_start_micros(e.start_micros);
  out->set_end_micros(e.end_micros);
}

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

// --- Control ---

// A dream's progress stream: messages from the brain (any thread) are queued
// and written one at a time; the stream ends after the message with done set.
// The sink outlives the stream harmlessly: after the call ends it drops what it
// is given. Finish is called outside the sink's lock: a finish that completes
// at once runs OnDone there, which takes the lock.
class DreamStream final : public grpc::ServerWriteReactor<v1::DreamProgress> {
 public:
  // The stream's state, shared with the brain's observer.
  class Sink {
   public:
    void Send(const v1::DreamProgress& p) EXCLUDES(mu_) {
      std::optional<grpc::Status> finish;
      DreamStream* stream;
      {
        MutexLock lock(&mu_);
        if (stream_ == nullptr || ending_) return;
        queue_.push_back(p);
        if (p.done()) ending_ = true;
        finish = PumpLocked();
        stream = stream_;
      }
      if (finish) stream->Finish(*finish);
    }
    void Fail(const grpc::Status& status) EXCLUDES(mu_) {
      DreamStream* stream;
      {
        MutexLock lock(&mu_);
        if (stream_ == nullptr || ending_) return;
        ending_ = true;
        if (writing_) {
          pending_status_ = status;
          return;
        }
        if (!FinishLocked()) return;
        stream = stream_;
      }
      stream->Finish(status);
    }

   private:
    friend class DreamStream;
    // Starts the next write; returns the status to finish with once nothing is
    // left to write after the last message.
    std::optional<grpc::Status> PumpLocked() REQUIRES(mu_) {
      if (writing_ || finished_) return std::nullopt;
      if (!queue_.empty()) {
        current_ = std::move(queue_.front());
        queue_.pop_front();
        writing_ = true;
        stream_->StartWrite(&current_);
        return std::nullopt;
      }
      if (ending_ && FinishLocked()) return pending_status_;
      return std::nullopt;
    }
    // True the first time: the caller calls Finish, after releasing mu_.
    bool FinishLocked() REQUIRES(mu_) {
      if (finished_) return false;
      finished_ = true;
      return true;
    }

    Mutex mu_;
    DreamStream* stream_ GUARDED_BY(mu_) = nullptr;  // null once the call is over
    std::deque<v1::DreamProgress> queue_ GUARDED_BY(mu_);
    v1::DreamProgress current_ GUARDED_BY(mu_);  // the write in flight
    bool writing_ GUARDED_BY(mu_) = false;
    bool ending_ GUARDED_BY(mu_) = false;    // no more messages are taken
    bool finished_ GUARDED_BY(mu_) = false;  // Finish was called
    grpc::Status pending_status_ GUARDED_BY(mu_) = grpc::Status::OK;
  };

  DreamStream() : sink_(std::make_shared<Sink>()) {
    MutexLock lock(&sink_->mu_);
    sink_->stream_ = this;
  }
  std::shared_ptr<Sink> sink() { return sink_; }

  void OnWriteDone(bool ok) override {
    std::optional<grpc::Status> finish;
    {
      MutexLock lock(&sink_->mu_);
      sink_->writing_ = false;
      if (!ok) {
        sink_->queue_.clear();
        if (sink_->FinishLocked())
          finish = grpc::Status(grpc::StatusCode::UNAVAILABLE, "write failed");
      } else {
        finish = sink_->PumpLocked();
      }
    }
    if (finish) Finish(*finish);
  }
  void OnCancel() override {
    bool finish = false;
    {
      MutexLock lock(&sink_->mu_);
      sink_->queue_.clear();
      sink_->ending_ = true;
      finish = !sink_->writing_ && sink_->FinishLocked();
    }
    if (finish) Finish(grpc::Status::CANCELLED);
  }
  void OnDone() override {
    {
      MutexLock lock(&sink_->mu_);
      sink_->stream_ = nullptr;
    }
    delete this;
  }

 private:
  std::shared_ptr<Sink> sink_;
};

class ControlService final : public v1::Control::CallbackService {
 public:
  ControlService(ServiceDeps d, std::shared_ptr<StoreReader> reader)
      : d_(d), reader_(std::move(reader)) {}

  grpc::ServerUnaryReactor* GetMode(grpc::CallbackServerContext* ctx,
                                    const v1::GetModeRequest*,
                                    v1::ModeReply* reply) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, reply] {
      reply->set_mode(std::string(ModeName(d_.brain->mode())));
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* SetMode(grpc::CallbackServerContext* ctx,
                                    const v1::SetModeRequest* request,
                                    v1::ModeReply* reply) override {
    // Answered once what the change recorded (an interrupted action) is durable.
    return OnStrandDeferred(d_, ctx, Role::kOperator, [this, request, reply](Done done) {
      StatusOr<Mode> previous = d_.brain->SetMode(request->mode(), done);
      if (!previous.ok()) {
        done(previous.status());
        return;
      }
      reply->set_mode(std::string(ModeName(d_.brain->mode())));
      reply->set_previous(std::string(ModeName(*previous)));
    });
  }
  grpc::ServerUnaryReactor* GetStatus(grpc::CallbackServerContext* ctx,
                                      const v1::GetStatusRequest*,
                                      v1::StatusReply* reply) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, reply] {
      ToProto(d_.brain->Summary(), reply);
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* GetParams(grpc::CallbackServerContext* ctx,
                                      const v1::GetParamsRequest*,
                                      v1::LearnerParams* reply) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, reply] {
      ToProto(d_.brain->Params(), reply);
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* SetParams(grpc::CallbackServerContext* ctx,
                                      const v1::SetParamsRequest* request,
                                      v1::LearnerParams* reply) override {
    // Answered once the change's record is committed.
    return OnStrandDeferred(d_, ctx, Role::kOperator, [this, request, reply](Done done) {
      Status s = d_.brain->SetParams(FromProto(*request), done);
      if (!s.ok()) {
        done(s);
        return;
      }
      ToProto(d_.brain->Params(), reply);
    });
  }
  grpc::ServerWriteReactor<v1::DreamProgress>* StartDreaming(
      grpc::CallbackServerContext* ctx,
      const v1::StartDreamingRequest* request) override {
    Status auth = Authorize(d_, ctx, Role::kOperator);
    if (!auth.ok())
      return new detail::FinishedWriter<v1::DreamProgress>(ToGrpcStatus(auth));
    auto* stream = new DreamStream();
    std::shared_ptr<DreamStream::Sink> sink = stream->sink();
    DreamRequest req = FromProto(*request);
    d_.brain->Post([this, req, sink] {
      Status s = d_.brain->StartDream(
          req, [sink](const DreamProgress& p) { sink->Send(ToProto(p)); });
      if (!s.ok()) sink->Fail(ToGrpcStatus(s));
    });
    return stream;
  }
  grpc::ServerUnaryReactor* CancelDreaming(grpc::CallbackServerContext* ctx,
                                           const v1::CancelDreamingRequest*,
                                           v1::CancelDreamingReply* reply) override {
    return OnStrand(d_, ctx, Role::kOperator, [this, reply] {
      reply->set_cancelled(d_.brain->CancelDream());
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* Snapshot(grpc::CallbackServerContext* ctx,
                                     const v1::SnapshotRequest*,
                                     v1::SnapshotReply* reply) override {
    return OnStrand(d_, ctx, Role::kOperator, [this, reply] {
      StatusOr<uint64_t> id = d_.brain->Snapshot();
      if (!id.ok()) return id.status();
      reply->set_snapshot_id(*id);
      return Status::Ok();
    });
  }
  grpc::ServerWriteReactor<v1::ExportChunk>* Export(
      grpc::CallbackServerContext* ctx, const v1::ExportRequest* request) override {
    Status auth = d_.auth->CheckExport(AuthorizationOf(ctx));
    if (!auth.ok())
      return new detail::FinishedWriter<v1::ExportChunk>(ToGrpcStatus(auth));
    // The exporter is taken on the strand; the export runs on a reader thread
    // and streams as the client takes its chunks, so neither the brain nor
    // gRPC's threads wait for it, and it is never held whole in memory.
    const std::string format = request->format().empty() ? "jsonl" : request->format();
    auto* stream = new ExportStream();
    d_.brain->Post([this, stream, format] {
      ExportFn fn = d_.brain->Exporter();
      if (!fn) {
        stream->Fail(grpc::Status(
            grpc::StatusCode::FAILED_PRECONDITION,
            "export: this aibod keeps no experience store (set state_dir in the config "
            "file)"));
        return;
      }
      Status queued =
          reader_->PostLong([stream, fn, format] { stream->Produce(fn, format); });
      if (!queued.ok()) stream->Fail(ToGrpcStatus(queued));
    });
    return stream;
  }

 private:
  ServiceDeps d_;
  std::shared_ptr<StoreReader> reader_;
};

// --- Policy ---

class PolicyService final : public v1::Policy::CallbackService {
 public:
  PolicyService(ServiceDeps d, std::shared_ptr<StoreReader> reader)
      : d_(d), reader_(std::move(reader)) {}

  grpc::ServerUnaryReactor* Query(grpc::CallbackServerContext* ctx,
                                  const v1::PolicyQuery* query,
                                  v1::PolicyAnswer* answer) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, query, answer] {
      AIBO_ASSIGN_OR_RETURN(PolicyAnswer a, d_.brain->Query(FromProto(*query)));
      ToProto(a, answer);
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* ListRewardEntries(
      grpc::CallbackServerContext* ctx, const v1::ListRewardEntriesRequest*,
      v1::ListRewardEntriesReply* reply) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, reply] {
      for (const RewardEntryInfo& e : d_.brain->RewardEntries()) {
        ToProto(e, reply->add_entries());
      }
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* DeleteRewardEntry(grpc::CallbackServerContext* ctx,
                                              const v1::DeleteRewardEntryRequest* request,
                                              v1::DeleteRewardEntryReply*) override {
    return OnStrandDeferred(d_, ctx, Role::kOperator, [this, request](Done done) {
      Status s = d_.brain->DeleteRewardEntry(request->id(), done);
      if (!s.ok()) done(s);
    });
  }
  grpc::ServerUnaryReactor* ListAmbiguities(grpc::CallbackServerContext* ctx,
                                            const v1::ListAmbiguitiesRequest*,
                                            v1::ListAmbiguitiesReply* reply) override {
    // The query (with copies of the reward model and state space) is taken
    // on the strand; the whole log is read on a reader thread.
    return OffStrand(
        d_, reader_.get(), ctx, Role::kViewer, [this] { return d_.brain->Ambiguities(); },
        [reply](const StatusOr<Brain::AmbiguityQuery>& query) -> Status {
          if (!query.ok()) return query.status();
          AIBO_ASSIGN_OR_RETURN(AmbiguityList list, (*query)());
          ToProto(list, reply);
          return Status::Ok();
        });
  }
  grpc::ServerUnaryReactor* ListEpisodes(grpc::CallbackServerContext* ctx,
                                         const v1::ListEpisodesRequest*,
                                         v1::ListEpisodesReply* reply) override {
    return OffStrand(
        d_, reader_.get(), ctx, Role::kViewer, [this] { return d_.brain->Episodes(); },
        [reply](const EpisodesFn& episodes) -> Status {
          AIBO_ASSIGN_OR_RETURN(std::vector<StoredEpisode> all, episodes());
          for (const StoredEpisode& e : all) FillEpisode(e, reply->add_episodes());
          return Status::Ok();
        });
  }
  grpc::ServerUnaryReactor* GetEpisode(grpc::CallbackServerContext* ctx,
                                       const v1::GetEpisodeRequest* request,
                                       v1::Episode* reply) override {
    return OffStrand(
        d_, reader_.get(), ctx, Role::kViewer, [this] { return d_.brain->Episodes(); },
        [request, reply](const EpisodesFn& episodes) -> Status {
          const std::string name = "id: episode " + std::to_string(request->id());
          StatusOr<std::vector<StoredEpisode>> all = episodes();
          if (!all.ok())
            return Status(all.status().code(), name + ": " + all.status().message());
          for (const StoredEpisode& e : *all) {
            if (e.id == request->id()) {
              FillEpisode(e, reply->mutable_summary());
              return Status::Ok();
            }
          }
          return NotFoundError(name + " is not in the log");
        });
  }
  grpc::ServerUnaryReactor* DeleteEpisode(grpc::CallbackServerContext* ctx,
                                          const v1::DeleteEpisodeRequest* request,
                                          v1::DeleteEpisodeReply*) override {
    // Blocks the strand while the learner is re-derived without the episode.
    return OnStrand(d_, ctx, Role::kOperator,
                    [this, request] { return d_.brain->DeleteEpisode(request->id()); });
  }

 private:
  ServiceDeps d_;
  std::shared_ptr<StoreReader> reader_;
};

// --- Events ---

// A subscriber's event stream, one write in flight. The hub wakes it on the
// publishing thread; its wake callback holds the state only weakly, so a
// publish after the call ended does nothing. A subscriber the hub found
// stalled (it read nothing while a whole queue went by) is ended with
// RESOURCE_EXHAUSTED. Finish is called outside the state's lock: a finish that
// completes at once runs OnDone there, which takes it.
class EventsStream final : public grpc::ServerWriteReactor<v1::Event> {
 public:
  EventsStream(EventHub* hub, bool skip_frames, grpc::CallbackServerContext* ctx,
               StreamLimiter::Slot slot)
      : hub_(hub), state_(std::make_shared<State>()), slot_(std::move(slot)) {
    std::weak_ptr<State> weak = state_;
    state_->canceller = std::make_unique<detail::CallCanceller>(ctx);
    subscriber_ = hub_->Subscribe(skip_frames, [weak] {
      auto s = weak.lock();
      if (!s) return;
      std::optional<grpc::Status> finish;
      EventsStream* stream;
      bool cancel;
      {
        MutexLock lock(&s->mu);
        finish = s->PumpLocked();
        stream = s->stream;
        cancel = std::exchange(s->cancel_due, false);
      }
      if (cancel) s->canceller->Cancel();
      if (finish) stream->Finish(*finish);
    });
    std::optional<grpc::Status> finish;
    {
      MutexLock lock(&state_->mu);
      state_->stream = this;
      state_->subscriber = subscriber_;
      // Tells the client it is subscribed: events from now on reach it.
      StartSendInitialMetadata();
      finish = state_->PumpLocked();
    }
    if (finish) Finish(*finish);
  }
  void OnSendInitialMetadataDone(bool) override {}

  void OnWriteDone(bool ok) override {
    std::optional<grpc::Status> finish;
    {
      MutexLock lock(&state_->mu);
      state_->writing = false;
      if (state_->pending_finish) {
        finish = *state_->pending_finish;
      } else if (!ok) {
        finish = state_->FinishLocked(grpc::Status::OK);
      } else {
        finish = state_->PumpLocked();
      }
    }
    if (finish) Finish(*finish);
  }
  void OnCancel() override {
    std::optional<grpc::Status> finish;
    {
      MutexLock lock(&state_->mu);
      finish = state_->FinishLocked(grpc::Status::CANCELLED);
    }
    if (finish) Finish(*finish);
  }
  void OnDone() override {
    hub_->Unsubscribe(subscriber_);
    {
      MutexLock lock(&state_->mu);
      state_->stream = nullptr;
    }
    delete this;
  }

 private:
  struct State {
    // Starts the next write if an event is queued; the status to finish with
    // now (see FinishLocked) when the hub found the subscriber stalled.
    std::optional<grpc::Status> PumpLocked() REQUIRES(mu) {
      if (stream == nullptr || finishing) return std::nullopt;
      if (!writing && subscriber->Pop(&event)) {
        writing = true;
        stream->StartWrite(&event);
        return std::nullopt;
      }
      if (!subscriber->stalled()) return std::nullopt;
      // Its write in flight would never complete: cancel it (the client sees
      // CANCELLED), then finish with why.
      if (writing) cancel_due = true;
      return FinishLocked(grpc::Status(
          grpc::StatusCode::RESOURCE_EXHAUSTED,
          "Events: the subscriber read nothing while " +
              std::to_string(subscriber->dropped_total()) +
              " events were dropped (event_queue, limits.event_queue_bytes); "
              "subscription dropped"));
    }
    // The status to finish with now (the caller calls Finish after releasing
    // mu), or none when the call is finishing already or once the write in
    // flight is done.
    std::optional<grpc::Status> FinishLocked(const grpc::Status& status) REQUIRES(mu) {
      if (finishing) return std::nullopt;
      finishing = true;
      if (!writing) return status;
      pending_finish = status;
      return std::nullopt;
    }

    Mutex mu;
    std::unique_ptr<detail::CallCanceller> canceller;  // set before the state is shared
    bool cancel_due GUARDED_BY(mu) = false;            // TryCancel once mu is released
    EventsStream* stream GUARDED_BY(mu) = nullptr;     // null until built, and once over
    std::shared_ptr<EventHub::Subscriber> subscriber GUARDED_BY(mu);
    v1::Event event GUARDED_BY(mu);  // the write in flight
    bool writing GUARDED_BY(mu) = false;
    bool finishing GUARDED_BY(mu) = false;
    std::optional<grpc::Status> pending_finish GUARDED_BY(mu);
  };

  EventHub* hub_;
  std::shared_ptr<State> state_;
  std::shared_ptr<EventHub::Subscriber> subscriber_;
  StreamLimiter::Slot slot_;
};

class EventsService final : public v1::Events::CallbackService {
 public:
  EventsService(ServiceDeps d, std::shared_ptr<StreamLimiter> streams)
      : d_(d), streams_(std::move(streams)) {}
  grpc::ServerWriteReactor<v1::Event>* Subscribe(
      grpc::CallbackServerContext* ctx, const v1::SubscribeRequest* request) override {
    StatusOr<StreamLimiter::Slot> slot = OpenSlot(d_, streams_.get(), ctx, Role::kViewer);
    if (!slot.ok())
      return new detail::FinishedWriter<v1::Event>(ToGrpcStatus(slot.status()));
    return new EventsStream(d_.hub, request->skip_frames(), ctx, std::move(*slot));
  }

 private:
  ServiceDeps d_;
  std::shared_ptr<StreamLimiter> streams_;
};

}  // namespace

std::vector<std::unique_ptr<grpc::Service>> MakeServices(const ServiceDeps& deps) {
  std::vector<std::unique_ptr<grpc::Service>> services;
  // One count of the long-lived streams, shared by the services that open them.
  auto streams = std::make_shared<StreamLimiter>(deps.limits.max_streams_per_peer,
                                                 deps.limits.max_streams);
  services.push_back(std::make_unique<RobotLinkService>(deps, streams));
  services.push_back(std::make_unique<TeleopService>(deps, streams));
  // Viewers' store reads share one set of reader threads; the services keep
  // it, so it is joined when they go, after the server stopped.
  auto reader = std::make_shared<StoreReader>();
  services.push_back(std::make_unique<ControlService>(deps, reader));
  services.push_back(std::make_unique<PolicyService>(deps, reader));
  services.push_back(std::make_unique<EventsService>(deps, streams));
  return services;
}

}  // namespace aibo::server
