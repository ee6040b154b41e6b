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
#include <mutex>
#include <optional>

namespace aibo::server::detail {

template <typename Request, typename Response>
class BidiStream : public grpc::ServerBidiReactor<Request, Response> {
 public:
  void Send(const Response& response) {
    std::lock_guard<std::recursive_mutex> lock(mu_);
    if (finishing_) return;
    queue_.push_back(response);
    if (!writing_) WriteNextLocked();
  }

  void FinishOnce(const grpc::Status& status) {
    std::lock_guard<std::recursive_mutex> lock(mu_);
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
  // The stream is over; called once, after which no reaction runs.
  virtual void OnStreamDone() = 0;

 private:
  void WriteNextLocked() {
    current_ = std::move(queue_.front());
    queue_.pop_front();
    writing_ = true;
    this->StartWrite(&current_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {
      OnReadsDone();
      return;
    }
    OnMessage(&in_);
    std::lock_guard<std::recursive_mutex> lock(mu_);
    if (!finishing_) this->StartRead(&in_);
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::recursive_mutex> lock(mu_);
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

  std::recursive_mutex mu_;
  std::deque<Response> queue_;  // GUARDED_BY(mu_)
  Response current_;            // GUARDED_BY(mu_)
  bool writing_ = false;        // GUARDED_BY(mu_)
  bool finishing_ = false;      // GUARDED_BY(mu_)
  std::optional<grpc::Status> pending_finish_;
  Request in_;
};

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_STREAM_H_
