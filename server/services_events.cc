// The Events service: each subscriber's bounded queue of the brain's events.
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
using detail::OpenSlot;
using detail::StreamLimiter;

// --- Events ---

// A subscriber's event stream, one write in flight. The hub wakes it on its
// fan-out thread (event_hub.h); its wake callback holds the state only
// weakly, so a publish after the call ended does nothing. A subscriber the hub found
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

std::unique_ptr<grpc::Service> detail::MakeEventsService(
    const ServiceDeps& deps, std::shared_ptr<StreamLimiter> streams) {
  return std::make_unique<EventsService>(deps, std::move(streams));
}

}  // namespace aibo::server
