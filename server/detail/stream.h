// BidiStream: a callback-API bidirectional reactor with a bounded write queue
// (one write in flight), finish-once, and reads handed to a subclass.
//
// The queue holds what the client has not read yet. A client that stops
// reading would make it grow without end, so past QueueLimits the queue is
// freed, the drop is counted, OnDropped runs and the call is cancelled: no
// status can reach a client behind a write it never reads (gRPC sends the
// status after the message in flight), so the client sees CANCELLED, and the
// call ends with RESOURCE_EXHAUSTED on the server's side.
//
// Thread-safe: Send and FinishOnce may be called from any thread, also after
// the stream ended (they do nothing then). The subclass decides when the
// object is deleted (OnStreamDone).
#ifndef AIBO_SERVER_DETAIL_STREAM_H_
#define AIBO_SERVER_DETAIL_STREAM_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <utility>

#include "common/mutex.h"
#include "common/thread_annotations.h"
#include "server/detail/call_canceller.h"

namespace aibo::server::detail {

// How much one stream may hold for a client that does not read.
struct QueueLimits {
  size_t max_messages = 256;                 // queued behind the write in flight
  size_t max_bytes = 1 << 20;                // their serialized size
  std::string what = "stream";               // names the stream in the status
  std::atomic<uint64_t>* dropped = nullptr;  // counts dropped clients; may be null
};

template <typename Request, typename Response>
class BidiStream : public grpc::ServerBidiReactor<Request, Response> {
 public:
  // `ctx` is the call's, to cancel it; null: the queue is unbounded.
  explicit BidiStream(QueueLimits limits = {}, grpc::CallbackServerContext* ctx = nullptr)
      : limits_(std::move(limits)), bounded_(ctx != nullptr), canceller_(ctx) {}

  void Send(const Response& response) EXCLUDES(mu_) {
    {
      MutexLock lock(&mu_);
      if (finishing_) return;
      const size_t bytes = response.ByteSizeLong();
      if (!bounded_ || !writing_ ||
          (queue_.size() < limits_.max_messages &&
           queued_bytes_ + bytes <= limits_.max_bytes)) {
        queue_.push_back(response);
        queued_bytes_ += bytes;
        if (!writing_) WriteNextLocked();
        return;
      }
      // Finished once the cancelled write in flight is done.
      pending_finish_ = grpc::Status(
          grpc::StatusCode::RESOURCE_EXHAUSTED,
          limits_.what + ": the client is not reading (" +
              std::to_string(queue_.size() + 1) + " messages, " +
              std::to_string(queued_bytes_ + bytes) + " bytes unread); stream dropped");
      std::deque<Response>().swap(queue_);
      queued_bytes_ = 0;
      finishing_ = true;
    }
    if (limits_.dropped != nullptr) limits_.dropped->fetch_add(1);
    OnDropped();
    canceller_.Cancel();
  }

  void FinishOnce(const grpc::Status& status) EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    if (finishing_) return;
    finishing_ = true;
    if (writing_) {
      pending_finish_ = status;
    } else {
      this->Finish(status);
    }
  }

 protected:
  void StartReading() { this->StartRead(&in_); }
  // A message arrived; the subclass must take it (it is reused).
  virtual void OnMessage(Request* message) = 0;
  // The client half-closed (or the call broke); by default ends the stream OK.
  virtual void OnReadsDone() { FinishOnce(grpc::Status::OK); }
  // The client was dropped for not reading; runs once, outside the lock, on
  // the thread that called Send. The stream ends later (OnStreamDone).
  virtual void OnDropped() {}
  // The stream is over; called once, after which no reaction runs. It may run
  // inside FinishOnce, so it must not call Send or FinishOnce itself.
  virtual void OnStreamDone() = 0;

 private:
  void WriteNextLocked() REQUIRES(mu_) {
    current_ = std::move(queue_.front());
    queue_.pop_front();
    queued_bytes_ -= current_.ByteSizeLong();
    writing_ = true;
    this->StartWrite(&current_);
  }

  void OnReadDone(bool ok) override EXCLUDES(mu_) {
    if (!ok) {
      OnReadsDone();
      return;
    }
    OnMessage(&in_);
    MutexLock lock(&mu_);
    if (!finishing_) this->StartRead(&in_);
  }

  void OnWriteDone(bool ok) override EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    writing_ = false;
    if (!ok) {
      queue_.clear();
      queued_bytes_ = 0;
    }
    if (!queue_.empty() && !finishing_) {
      WriteNextLocked();
      return;
    }
    if (!ok && !finishing_) {
      finishing_ = true;
      this->Finish(grpc::Status(grpc::StatusCode::UNAVAILABLE, "write failed"));
      return;
    }
    if (pending_finish_.has_value()) {
      this->Finish(*pending_finish_);
      pending_finish_.reset();
    }
  }

  void OnCancel() override { FinishOnce(grpc::Status::CANCELLED); }
  void OnDone() override { OnStreamDone(); }

  // Not recursive: writes never complete inline, and a Finish that does runs
  // only OnStreamDone, which must not take it.
  const QueueLimits limits_;
  const bool bounded_;
  const CallCanceller canceller_;
  Mutex mu_;
  std::deque<Response> queue_ GUARDED_BY(mu_);
  size_t queued_bytes_ GUARDED_BY(mu_) = 0;  // serialized size of queue_
  Response current_ GUARDED_BY(mu_);         // the write in flight
  bool writing_ GUARDED_BY(mu_) = false;
  bool finishing_ GUARDED_BY(mu_) = false;
  std::optional<grpc::Status> pending_finish_ GUARDED_BY(mu_);
  Request in_;  // the read in flight; only reactions touch it, one at a time
};

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_STREAM_H_
