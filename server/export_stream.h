// ExportStream: the server stream of Control.Export. The export is written on
// a store reader thread (Produce) into chunks of kChunkBytes that go out one
// write at a time; while kMaxQueuedChunks wait for the client the writer
// blocks, so an export costs a few chunks of memory however large the log is,
// and a client that stops taking chunks holds one reader thread, not the log.
// The chunks are those the export was always cut into: every one kChunkBytes
// but the last.
//
// Thread-safety: Produce on one thread (once), Fail from any; gRPC calls the
// reactions on its threads. The object deletes itself once the call is over
// and Produce (or Fail) has returned.
#ifndef AIBO_SERVER_EXPORT_STREAM_H_
#define AIBO_SERVER_EXPORT_STREAM_H_

#include <grpcpp/grpcpp.h>

#include <cstddef>
#include <deque>
#include <functional>
#include <string>

#include "aibo/v1/control.pb.h"
#include "common/mutex.h"
#include "common/thread_annotations.h"
#include "server/learner_driver.h"

namespace aibo::server {

class ExportStream final : public grpc::ServerWriteReactor<v1::ExportChunk> {
 public:
  static constexpr size_t kChunkBytes = 64 * 1024;
  static constexpr size_t kMaxQueuedChunks = 4;

  ExportStream() = default;

  // Writes the export of `format` through `fn` into the stream and finishes
  // the call with its status: OK once every chunk is written, the export's
  // error (after the chunks already sent), UNAVAILABLE when the client stops
  // taking chunks, CANCELLED when it went away. Blocks while the queue is full.
  // `produced`, when set, is called once the export is written and before
  // the call can finish (the store reader's release: the thread is free).
  void Produce(const ExportFn& fn, const std::string& format,
               const std::function<void()>& produced = {}) EXCLUDES(mu_);
  // Finishes the call with `status`, nothing written (the export could not
  // start). Instead of Produce.
  void Fail(const grpc::Status& status) EXCLUDES(mu_);

  void OnWriteDone(bool ok) override EXCLUDES(mu_);
  void OnCancel() override EXCLUDES(mu_);
  void OnDone() override EXCLUDES(mu_);

 private:
  class Sink;
  // Queues one chunk; false once the client is gone (the export stops).
  bool Push(std::string chunk) EXCLUDES(mu_);
  // Takes the next queued chunk into chunk_; the caller then StartWrite()s.
  void TakeNextLocked() REQUIRES(mu_);
  // Marks the call finished; true when the caller must Finish() it now.
  bool FinishLocked(const grpc::Status& status, grpc::Status* out) REQUIRES(mu_);
  // Produce or Fail is over: finishes the call if nothing is in flight, and
  // deletes the object if the call is over already.
  void ProducerDone(const grpc::Status& status) EXCLUDES(mu_);

  Mutex mu_;
  CondVar room_;  // a queued chunk went out, or the call ended
  std::deque<std::string> queue_ GUARDED_BY(mu_);
  v1::ExportChunk chunk_;  // the write in flight; touched only by its owner
  bool writing_ GUARDED_BY(mu_) = false;
  bool gone_ GUARDED_BY(mu_) = false;      // cancelled, or a write failed
  bool finished_ GUARDED_BY(mu_) = false;  // Finish called (or due)
  bool produced_ GUARDED_BY(mu_) = false;  // Produce or Fail returned
  bool call_done_ GUARDED_BY(mu_) = false;
  grpc::Status final_ GUARDED_BY(mu_);  // the export's own status
};

}  // namespace aibo::server

#endif  // AIBO_SERVER_EXPORT_STREAM_H_
