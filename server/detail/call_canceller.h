// CallCanceller: cancels one server call from any thread, at any time, also
// after the call has ended.
//
// Why not CallbackServerContext::TryCancel: the context is freed as soon as
// the reactor's OnDone returns, and a stream that decides to drop its client
// on one thread (the brain's strand, the event hub's publisher) cannot know
// that OnDone is not running on another. The canceller holds a reference to
// the call itself (grpc_call_ref), so cancelling stays valid until the
// canceller goes; cancelling an ended call does nothing.
//
// Thread-safe. Cancel must not be called holding a lock a reaction takes:
// gRPC may run the call's reactions (OnCancel, a failed write) inline.
#ifndef AIBO_SERVER_DETAIL_CALL_CANCELLER_H_
#define AIBO_SERVER_DETAIL_CALL_CANCELLER_H_

#include <grpc/grpc.h>
#include <grpcpp/grpcpp.h>

namespace aibo::server::detail {

class CallCanceller {
 public:
  // Null `ctx`: Cancel does nothing. Call while the call is live (from the
  // method handler that created the reactor).
  explicit CallCanceller(grpc::CallbackServerContext* ctx)
      : call_(ctx == nullptr ? nullptr : ctx->c_call()) {
    if (call_ != nullptr) grpc_call_ref(call_);
  }
  ~CallCanceller() {
    if (call_ != nullptr) grpc_call_unref(call_);
  }
  CallCanceller(const CallCanceller&) = delete;
  CallCanceller& operator=(const CallCanceller&) = delete;

  // The client sees CANCELLED; the server's reactions run as for any cancel.
  void Cancel() const {
    if (call_ != nullptr) grpc_call_cancel(call_, nullptr);
  }

 private:
  grpc_call* const call_;
};

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_CALL_CANCELLER_H_
