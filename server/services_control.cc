// The Control service: modes, status, episodes, rewards, dreams, export.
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
using detail::AuthorizationOf;
using detail::Authorize;
using detail::Done;
using detail::OnStrand;
using detail::OnStrandDeferred;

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
    Status auth = d_.auth->CheckExport(AuthorizationOf(ctx), detail::ViaOf(ctx));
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
          reader_->PostLong([stream, fn, format](const StoreReader::Release& release) {
            stream->Produce(fn, format, release);
          });
      if (!queued.ok()) stream->Fail(ToGrpcStatus(queued));
    });
    return stream;
  }

 private:
  ServiceDeps d_;
  std::shared_ptr<StoreReader> reader_;
};

}  // namespace

std::unique_ptr<grpc::Service> detail::MakeControlService(
    const ServiceDeps& deps, std::shared_ptr<StoreReader> reader) {
  return std::make_unique<ControlService>(deps, std::move(reader));
}

}  // namespace aibo::server
