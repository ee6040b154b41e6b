#include "server/export_stream.h"

#include <ostream>
#include <streambuf>
#include <utility>
#include <vector>

#include "common/grpc_status.h"

namespace aibo::server {

// Cuts what the export writes into chunks of kChunkBytes and hands each to the
// stream. Once the client is gone it refuses more, so the ostream goes bad and
// the export stops at its next record.
class ExportStream::Sink final : public std::streambuf {
 public:
  explicit Sink(ExportStream* stream) : stream_(stream), buf_(kChunkBytes) {
    setp(buf_.data(), buf_.data() + buf_.size());
  }
  // Hands over the last, partial chunk. False when the client is gone.
  bool Close() { return Hand(); }

 protected:
  int_type overflow(int_type c) override {
    if (!Hand()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }

 private:
  bool Hand() {
    if (failed_) return false;
    const auto n = static_cast<size_t>(pptr() - pbase());
    if (n > 0 && !stream_->Push(std::string(pbase(), n))) failed_ = true;
    setp(buf_.data(), buf_.data() + buf_.size());
    return !failed_;
  }

  ExportStream* const stream_;
  std::vector<char> buf_;
  bool failed_ = false;
};

void ExportStream::Produce(const ExportFn& fn, const std::string& format,
                           const std::function<void()>& produced) {
  Sink sink(this);
  std::ostream out(&sink);
  Status s = fn(format, &out);
  if (s.ok() && !sink.Close()) s = UnavailableError("export: the client went away");
  if (produced) produced();
  ProducerDone(ToGrpcStatus(s));
}

void ExportStream::Fail(const grpc::Status& status) { ProducerDone(status); }

bool ExportStream::Push(std::string chunk) {
  {
    MutexLock lock(&mu_);
    room_.Wait(&mu_,
               [&]() REQUIRES(mu_) { return gone_ || queue_.size() < kMaxQueuedChunks; });
    if (gone_) return false;
    queue_.push_back(std::move(chunk));
    if (writing_) return true;
    TakeNextLocked();
  }
  StartWrite(&chunk_);
  return true;
}

void ExportStream::TakeNextLocked() {
  chunk_.set_data(std::move(queue_.front()));
  queue_.pop_front();
  writing_ = true;
  room_.SignalAll();
}

bool ExportStream::FinishLocked(const grpc::Status& status, grpc::Status* out) {
  if (finished_) return false;
  finished_ = true;
  *out = status;
  return true;
}

// Finish and StartWrite are called outside mu_: OnDone may run inside Finish.
void ExportStream::OnWriteDone(bool ok) {
  grpc::Status finish;
  bool do_finish = false;
  bool write = false;
  {
    MutexLock lock(&mu_);
    writing_ = false;
    if (!ok) {
      gone_ = true;
      queue_.clear();
      room_.SignalAll();
      do_finish = FinishLocked(
          grpc::Status(grpc::StatusCode::UNAVAILABLE, "export: write failed"), &finish);
    } else if (!queue_.empty() && !gone_) {
      TakeNextLocked();
      write = true;
    } else if (produced_ || gone_) {
      do_finish = FinishLocked(
          gone_ ? grpc::Status(grpc::StatusCode::CANCELLED, "export: cancelled") : final_,
          &finish);
    }
  }
  if (write) {
    StartWrite(&chunk_);
  } else if (do_finish) {
    Finish(finish);
  }
}

void ExportStream::OnCancel() {
  grpc::Status finish;
  bool do_finish = false;
  {
    MutexLock lock(&mu_);
    gone_ = true;
    queue_.clear();
    room_.SignalAll();
    if (!writing_) {
      do_finish = FinishLocked(
          grpc::Status(grpc::StatusCode::CANCELLED, "export: cancelled"), &finish);
    }
  }
  if (do_finish) Finish(finish);
}

void ExportStream::ProducerDone(const grpc::Status& status) {
  grpc::Status finish;
  bool do_finish = false;
  bool last = false;
  {
    MutexLock lock(&mu_);
    produced_ = true;
    final_ = status;
    if (!status.ok()) queue_.clear();  // the call ends with the error
    if (!writing_ && queue_.empty()) do_finish = FinishLocked(status, &finish);
    last = call_done_;
  }
  if (do_finish) {
    Finish(finish);  // OnDone, now or later, deletes this
    return;
  }
  if (last) delete this;
}

void ExportStream::OnDone() {
  bool last = false;
  {
    MutexLock lock(&mu_);
    call_done_ = true;
    gone_ = true;
    room_.SignalAll();
    last = produced_;
  }
  if (last) delete this;
}

}  // namespace aibo::server
