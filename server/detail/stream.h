// BidiStream: a callback-API bidirectional reactor with a write queue (one
// write in flight), finish-once, and reads handed to a subclass.
//
// Thread-safe: Send and FinishOnce may be called from any thread, also after
// the stream ended (they do nothing then). The subclass decides when the
// object is deleted (OnStreamDone).
#ifndef AIBO_SERVER_DETAIL_STREAM_H_
#define AIBO_SERVER_DETAIL_STREAM_H_

#include <grpcpp/grpcpp.h>

#include <deque>
#include <optional>

#include "common/mutex.h"
#include "common/thread_annotations.h"

namespace aibo::server::detail {

template <typename Request, typename Response>
class BidiStream : public grpc::ServerBidiReactor<Request, Response> {
 public:
  void Send(const Response& response) EXCLUDES(mu_) {
    MutexLock lock(&mu_);
    if (finishing_) return;
    queue_.push_back(response);
    if (!writing_) WriteNextLocked();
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
  // The stream is over; called once, after which no reaction runs. It may run
  // inside FinishOnce, so it must not call Send or FinishOnce itself.
  virtual void OnStreamDone() = 0;

 private:
  void WriteNextLocked() REQUIRES(mu_) {
    current_ = std::move(queue_.front());
    queue_.pop_front();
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
    if (!ok) queue_.clear();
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
  Mutex mu_;
  std::deque<Response> queue_ GUARDED_BY(mu_);
  Response current_ GUARDED_BY(mu_);  // the write in flight
  bool writing_ GUARDED_BY(mu_) = false;
  bool finishing_ GUARDED_BY(mu_) = false;
  std::optional<grpc::Status> pending_finish_ GUARDED_BY(mu_);
  Request in_;  // the read in flight; only reactions touch it, one at a time
};

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_STREAM_H_
