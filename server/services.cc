#include "server/services.h"

#include <algorithm>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "aibo/v1/policy.grpc.pb.h"
#include "aibo/v1/robot_link.grpc.pb.h"
#include "aibo/v1/teleop.grpc.pb.h"
#include "common/grpc_status.h"
#include "server/brain.h"
#include "server/detail/finished.h"
#include "server/detail/stream.h"
#include "server/event_hub.h"
#include "server/security.h"

namespace aibo::server {
namespace {

namespace v1 = aibo::v1;

Status Authorize(const ServiceDeps& d, grpc::CallbackServerContext* ctx, Role role) {
  const auto& md = ctx->client_metadata();
  const auto it = md.find("authorization");
  std::string_view value;
  if (it != md.end()) value = std::string_view(it->second.data(), it->second.size());
  return d.auth->Check(value, role);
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

void FillEpisode(const StoredEpisode& e, v1::EpisodeSummary* out) {
  out->set_id(e.id);
  out->set_steps(static_cast<uint32_t>(e.transitions));
  out->set_outcome(static_cast<v1::Outcome>(e.outcome));
  out->set_finished(e.finished);
  out->set_mode(e.mode);
  out->set_start_micros(e.start_micros);
  out->set_end_micros(e.end_micros);
}

// Streams a finished export in chunks, one write in flight.
class ExportWriter final : public grpc::ServerWriteReactor<v1::ExportChunk> {
 public:
  explicit ExportWriter(std::string data) : data_(std::move(data)) { WriteNext(); }
  void OnWriteDone(bool ok) override {
    if (!ok) {
      Finish(grpc::Status(grpc::StatusCode::UNAVAILABLE, "export: write failed"));
      return;
    }
    WriteNext();
  }
  void OnDone() override { delete this; }

 private:
  static constexpr size_t kChunk = 64 * 1024;
  void WriteNext() {
    if (offset_ >= data_.size()) {
      Finish(grpc::Status::OK);
      return;
    }
    const size_t n = std::min(kChunk, data_.size() - offset_);
    chunk_.set_data(data_.substr(offset_, n));
    offset_ += n;
    StartWrite(&chunk_);
  }
  std::string data_;
  size_t offset_ = 0;
  v1::ExportChunk chunk_;
};

// --- RobotLink ---

class RobotLinkStream final
    : public detail::BidiStream<v1::BridgeMessage, v1::RobotCommand>,
      public RobotChannel {
 public:
  RobotLinkStream(Brain* brain, std::string peer)
      : brain_(brain), peer_(std::move(peer)) {
    brain_->Post([this] {
      Status s = brain_->AttachRobot(this);
      if (!s.ok()) FinishOnce(ToGrpcStatus(s));
    });
    StartReading();
  }
  void Send(const v1::RobotCommand& command) override {
    detail::BidiStream<v1::BridgeMessage, v1::RobotCommand>::Send(command);
  }
  std::string peer() const override { return peer_; }

 private:
  void OnMessage(v1::BridgeMessage* message) override {
    auto m = std::make_shared<v1::BridgeMessage>(std::move(*message));
    message->Clear();
    brain_->Post([this, m] { brain_->OnBridgeMessage(this, *m); });
  }
  // Through the strand, so that a refusal decided there (a second client) is
  // the status the client sees even when it half-closes at once.
  void OnReadsDone() override {
    brain_->Post([this] { FinishOnce(grpc::Status::OK); });
  }
  void OnStreamDone() override {
    brain_->Post([this] {
      brain_->DetachRobot(this);
      delete this;
    });
  }

  Brain* brain_;
  std::string peer_;
};

class RobotLinkService final : public v1::RobotLink::CallbackService {
 public:
  explicit RobotLinkService(ServiceDeps d) : d_(d) {}
  grpc::ServerBidiReactor<v1::BridgeMessage, v1::RobotCommand>* Connect(
      grpc::CallbackServerContext* ctx) override {
    Status auth = Authorize(d_, ctx, Role::kRobot);
    if (!auth.ok()) {
      return new detail::FinishedBidi<v1::BridgeMessage, v1::RobotCommand>(
          ToGrpcStatus(auth));
    }
    return new RobotLinkStream(d_.brain, ctx->peer());
  }

 private:
  ServiceDeps d_;
};

// --- Teleop ---

class TeleopStream final : public detail::BidiStream<v1::TeleopRequest, v1::TeleopUpdate>,
                           public TeleopChannel {
 public:
  TeleopStream(Brain* brain, std::string peer) : brain_(brain), peer_(std::move(peer)) {
    brain_->Post([this] {
      Status s = brain_->AttachTeleop(this);
      if (!s.ok()) FinishOnce(ToGrpcStatus(s));
    });
    StartReading();
  }
  void Send(const v1::TeleopUpdate& update) override {
    detail::BidiStream<v1::TeleopRequest, v1::TeleopUpdate>::Send(update);
  }
  void Close(const Status& status) override { FinishOnce(ToGrpcStatus(status)); }
  std::string peer() const override { return peer_; }

 private:
  void OnMessage(v1::TeleopRequest* message) override {
    auto m = std::make_shared<v1::TeleopRequest>(std::move(*message));
    message->Clear();
    brain_->Post([this, m] { brain_->OnTeleopRequest(this, *m); });
  }
  // Through the strand, so that a refusal decided there (a second client) is
  // the status the client sees even when it half-closes at once.
  void OnReadsDone() override {
    brain_->Post([this] { FinishOnce(grpc::Status::OK); });
  }
  void OnStreamDone() override {
    brain_->Post([this] {
      brain_->DetachTeleop(this);
      delete this;
    });
  }

  Brain* brain_;
  std::string peer_;
};

class TeleopService final : public v1::Teleop::CallbackService {
 public:
  explicit TeleopService(ServiceDeps d) : d_(d) {}
  grpc::ServerBidiReactor<v1::TeleopRequest, v1::TeleopUpdate>* Drive(
      grpc::CallbackServerContext* ctx) override {
    Status auth = Authorize(d_, ctx, Role::kOperator);
    if (!auth.ok()) {
      return new detail::FinishedBidi<v1::TeleopRequest, v1::TeleopUpdate>(
          ToGrpcStatus(auth));
    }
    return new TeleopStream(d_.brain, ctx->peer());
  }

 private:
  ServiceDeps d_;
};

// --- Control ---

// A dream's progress stream: messages from the brain (any thread) are queued
// and written one at a time; the stream ends after the message with done set.
// The sink outlives the stream harmlessly: after the call ends it drops what it
// is given.
class DreamStream final : public grpc::ServerWriteReactor<v1::DreamProgress> {
 public:
  class Sink {
   public:
    void Send(const v1::DreamProgress& p) {
      std::lock_guard<std::mutex> lock(mu_);
      if (stream_ != nullptr) stream_->SendLocked(p);
    }
    void Fail(const grpc::Status& status) {
      std::lock_guard<std::mutex> lock(mu_);
      if (stream_ != nullptr) stream_->FailLocked(status);
    }

   private:
    friend class DreamStream;
    std::mutex mu_;
    DreamStream* stream_ = nullptr;  // GUARDED_BY(mu_)
  };

  DreamStream() : sink_(std::make_shared<Sink>()) { sink_->stream_ = this; }
  std::shared_ptr<Sink> sink() { return sink_; }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::mutex> lock(sink_->mu_);
    writing_ = false;
    if (!ok) {
      queue_.clear();
      FinishLocked(grpc::Status(grpc::StatusCode::UNAVAILABLE, "write failed"));
      return;
    }
    PumpLocked();
  }
  void OnCancel() override {
    std::lock_guard<std::mutex> lock(sink_->mu_);
    queue_.clear();
    ending_ = true;
    if (!writing_) FinishLocked(grpc::Status::CANCELLED);
  }
  void OnDone() override {
    {
      std::lock_guard<std::mutex> lock(sink_->mu_);
      sink_->stream_ = nullptr;
    }
    delete this;
  }

 private:
  void SendLocked(const v1::DreamProgress& p) {
    if (ending_) return;
    queue_.push_back(p);
    if (p.done()) ending_ = true;
    PumpLocked();
  }
  void FailLocked(const grpc::Status& status) {
    if (ending_) return;
    ending_ = true;
    if (!writing_)
      FinishLocked(status);
    else
      pending_status_ = status;
  }
  void PumpLocked() {
    if (writing_ || finished_) return;
    if (!queue_.empty()) {
      current_ = std::move(queue_.front());
      queue_.pop_front();
      writing_ = true;
      StartWrite(&current_);
      return;
    }
    if (ending_) FinishLocked(pending_status_);
  }
  void FinishLocked(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    Finish(status);
  }

  std::shared_ptr<Sink> sink_;
  std::deque<v1::DreamProgress> queue_;  // GUARDED_BY(sink_->mu_)
  v1::DreamProgress current_;
  bool writing_ = false;
  bool ending_ = false;    // no more messages are taken
  bool finished_ = false;  // Finish was called
  grpc::Status pending_status_ = grpc::Status::OK;
};

class ControlService final : public v1::Control::CallbackService {
 public:
  explicit ControlService(ServiceDeps d) : d_(d) {}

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
      d_.brain->FillStatus(reply);
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* GetParams(grpc::CallbackServerContext* ctx,
                                      const v1::GetParamsRequest*,
                                      v1::LearnerParams* reply) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, reply] {
      d_.brain->FillParams(reply);
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* SetParams(grpc::CallbackServerContext* ctx,
                                      const v1::SetParamsRequest* request,
                                      v1::LearnerParams* reply) override {
    // Answered once the change's record is committed.
    return OnStrandDeferred(d_, ctx, Role::kOperator, [this, request, reply](Done done) {
      Status s = d_.brain->SetParams(*request, done);
      if (!s.ok()) {
        done(s);
        return;
      }
      d_.brain->FillParams(reply);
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
    v1::StartDreamingRequest req = *request;
    d_.brain->Post([this, req, sink] {
      Status s = d_.brain->StartDream(
          req, [sink](const v1::DreamProgress& p) { sink->Send(p); });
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
    Status auth = Authorize(d_, ctx, Role::kViewer);
    if (!auth.ok())
      return new detail::FinishedWriter<v1::ExportChunk>(ToGrpcStatus(auth));
    // The exporter is taken on the strand; the export itself reads committed data
    // through the store's own connections, here, so the brain keeps running.
    std::promise<ExportFn> taken;
    std::future<ExportFn> exporter = taken.get_future();
    d_.brain->Post([this, &taken] { taken.set_value(d_.brain->Exporter()); });
    ExportFn fn = exporter.get();
    if (!fn) {
      return new detail::FinishedWriter<v1::ExportChunk>(grpc::Status(
          grpc::StatusCode::FAILED_PRECONDITION,
          "export: this aibod keeps no experience store (set state_dir in the config "
          "file)"));
    }
    const std::string format = request->format().empty() ? "jsonl" : request->format();
    std::ostringstream out;
    Status s = fn(format, &out);
    if (!s.ok()) return new detail::FinishedWriter<v1::ExportChunk>(ToGrpcStatus(s));
    return new ExportWriter(std::move(out).str());
  }

 private:
  ServiceDeps d_;
};

// --- Policy ---

class PolicyService final : public v1::Policy::CallbackService {
 public:
  explicit PolicyService(ServiceDeps d) : d_(d) {}

  grpc::ServerUnaryReactor* Query(grpc::CallbackServerContext* ctx,
                                  const v1::PolicyQuery* query,
                                  v1::PolicyAnswer* answer) override {
    return OnStrand(d_, ctx, Role::kViewer,
                    [this, query, answer] { return d_.brain->Query(*query, answer); });
  }
  grpc::ServerUnaryReactor* ListRewardEntries(
      grpc::CallbackServerContext* ctx, const v1::ListRewardEntriesRequest*,
      v1::ListRewardEntriesReply* reply) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, reply] {
      d_.brain->ListRewardEntries(reply);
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
  grpc::ServerUnaryReactor* ListEpisodes(grpc::CallbackServerContext* ctx,
                                         const v1::ListEpisodesRequest*,
                                         v1::ListEpisodesReply* reply) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, reply] {
      AIBO_ASSIGN_OR_RETURN(std::vector<StoredEpisode> all, d_.brain->Episodes());
      for (const StoredEpisode& e : all) FillEpisode(e, reply->add_episodes());
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* GetEpisode(grpc::CallbackServerContext* ctx,
                                       const v1::GetEpisodeRequest* request,
                                       v1::Episode* reply) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, request, reply] {
      const std::string name = "id: episode " + std::to_string(request->id());
      StatusOr<std::vector<StoredEpisode>> all = d_.brain->Episodes();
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
};

// --- Events ---

class EventsStream final : public grpc::ServerWriteReactor<v1::Event> {
 public:
  EventsStream(EventHub* hub, bool skip_frames)
      : hub_(hub), shared_(std::make_shared<Shared>()) {
    shared_->stream = this;
    std::weak_ptr<Shared> weak = shared_;
    subscriber_ = hub_->Subscribe(skip_frames, [weak] {
      if (auto s = weak.lock()) {
        std::lock_guard<std::recursive_mutex> lock(s->mu);
        if (s->stream != nullptr) s->stream->PumpLocked();
      }
    });
    std::lock_guard<std::recursive_mutex> lock(shared_->mu);
    // Tells the client it is subscribed: events from now on reach it.
    StartSendInitialMetadata();
    PumpLocked();
  }
  void OnSendInitialMetadataDone(bool) override {}

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::recursive_mutex> lock(shared_->mu);
    writing_ = false;
    if (pending_finish_) {
      Finish(grpc::Status::CANCELLED);
      return;
    }
    if (!ok) {
      FinishLocked(grpc::Status::OK);
      return;
    }
    PumpLocked();
  }
  void OnCancel() override {
    std::lock_guard<std::recursive_mutex> lock(shared_->mu);
    FinishLocked(grpc::Status::CANCELLED);
  }
  void OnDone() override {
    hub_->Unsubscribe(subscriber_);
    {
      std::lock_guard<std::recursive_mutex> lock(shared_->mu);
      shared_->stream = nullptr;
    }
    delete this;
  }

 private:
  struct Shared {
    std::recursive_mutex mu;
    EventsStream* stream = nullptr;  // GUARDED_BY(mu)
  };
  void PumpLocked() {
    if (writing_ || finishing_) return;
    if (subscriber_->Pop(&event_)) {
      writing_ = true;
      StartWrite(&event_);
    }
  }
  void FinishLocked(const grpc::Status& status) {
    if (finishing_) return;
    finishing_ = true;
    if (!writing_)
      Finish(status);
    else
      pending_finish_ = true;
  }

  EventHub* hub_;
  std::shared_ptr<Shared> shared_;
  std::shared_ptr<EventHub::Subscriber> subscriber_;
  v1::Event event_;
  bool writing_ = false;
  bool finishing_ = false;
  bool pending_finish_ = false;
};

class EventsService final : public v1::Events::CallbackService {
 public:
  explicit EventsService(ServiceDeps d) : d_(d) {}
  grpc::ServerWriteReactor<v1::Event>* Subscribe(
      grpc::CallbackServerContext* ctx, const v1::SubscribeRequest* request) override {
    Status auth = Authorize(d_, ctx, Role::kViewer);
    if (!auth.ok()) return new detail::FinishedWriter<v1::Event>(ToGrpcStatus(auth));
    return new EventsStream(d_.hub, request->skip_frames());
  }

 private:
  ServiceDeps d_;
};

}  // namespace

std::vector<std::unique_ptr<grpc::Service>> MakeServices(const ServiceDeps& deps) {
  std::vector<std::unique_ptr<grpc::Service>> services;
  services.push_back(std::make_unique<RobotLinkService>(deps));
  services.push_back(std::make_unique<TeleopService>(deps));
  services.push_back(std::make_unique<ControlService>(deps));
  services.push_back(std::make_unique<PolicyService>(deps));
  services.push_back(std::make_unique<EventsService>(deps));
  return services;
}

}  // namespace aibo::server
