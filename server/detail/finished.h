// Reactors that end a call at once with a status, for calls refused before
// they start (a bad token, aibod still starting, no store): the call's only
// reaction is OnDone, which deletes the reactor.
//
// Thread-safe in the way of any gRPC reactor: constructed on the handler's
// thread, deleted on gRPC's.
#ifndef AIBO_SERVER_DETAIL_FINISHED_H_
#define AIBO_SERVER_DETAIL_FINISHED_H_

#include <grpcpp/grpcpp.h>

namespace aibo::server::detail {

// A bidirectional-streaming reactor that ends at once with `status`.
template <typename Request, typename Response>
class FinishedBidi final : public grpc::ServerBidiReactor<Request, Response> {
 public:
  explicit FinishedBidi(const grpc::Status& status) { this->Finish(status); }
  void OnDone() override { delete this; }
};

// A server-streaming reactor that ends at once with `status`.
template <typename Response>
class FinishedWriter final : public grpc::ServerWriteReactor<Response> {
 public:
  explicit FinishedWriter(const grpc::Status& status) { this->Finish(status); }
  void OnDone() override { delete this; }
};

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_FINISHED_H_
