// What the gRPC services of aibod share (services_*.cc): the caller's
// authorization, a place among the long-lived streams, the metrics
// counters, and running a unary call's body on the brain's strand or a
// store read off it. For server/ alone.
#ifndef AIBO_SERVER_DETAIL_SERVICE_CALLS_H_
#define AIBO_SERVER_DETAIL_SERVICE_CALLS_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string_view>
#include <utility>

#include "aibo/v1/policy.pb.h"
#include "common/grpc_status.h"
#include "common/status.h"
#include "server/brain.h"
#include "server/detail/stream_limiter.h"
#include "server/metrics.h"
#include "server/security.h"
#include "server/services.h"
#include "server/store_reader.h"

namespace aibo::server::detail {

// The call's "authorization" metadata value; empty when it has none.
inline std::string_view AuthorizationOf(grpc::CallbackServerContext* ctx) {
  const auto& md = ctx->client_metadata();
  const auto it = md.find("authorization");
  if (it == md.end()) return {};
  return std::string_view(it->second.data(), it->second.size());
}

// Where the call came in: gRPC names a Unix socket's peer "unix:...".
inline Via ViaOf(grpc::CallbackServerContext* ctx) {
  return ctx->peer().rfind("unix:", 0) == 0 ? Via::kLocalSocket : Via::kNetwork;
}

inline Status Authorize(const ServiceDeps& d, grpc::CallbackServerContext* ctx,
                        Role role) {
  return d.auth->Check(AuthorizationOf(ctx), role, ViaOf(ctx));
}

// The caller's place among the open long-lived streams: authorized and
// within the limits, or the status to refuse the call with (counted).
inline StatusOr<StreamLimiter::Slot> OpenSlot(const ServiceDeps& d,
                                              StreamLimiter* streams,
                                              grpc::CallbackServerContext* ctx,
                                              Role role) {
  AIBO_RETURN_IF_ERROR(Authorize(d, ctx, role));
  StatusOr<StreamLimiter::Slot> slot = streams->Acquire(ctx->peer());
  if (!slot.ok() && d.metrics != nullptr) d.metrics->refused_streams.fetch_add(1);
  return slot;
}

// A counter of d's metrics, or null when nothing is counted.
inline std::atomic<uint64_t>* Counter(const ServiceDeps& d,
                                      std::atomic<uint64_t> Metrics::*field) {
  return d.metrics == nullptr ? nullptr : &(d.metrics->*field);
}

// Runs `body` on the brain's strand and finishes the call later, once `body`
// calls its completion (e.g. once the store committed what the call changed),
// exactly once.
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

// Runs `body` on the brain's strand and finishes the unary call with its Status.
template <typename Body>
grpc::ServerUnaryReactor* OnStrand(const ServiceDeps& d, grpc::CallbackServerContext* ctx,
                                   Role role, Body body) {
  return OnStrandDeferred(d, ctx, role,
                          [body = std::move(body)](Done done) mutable { done(body()); });
}

// Runs a viewer's read of the store off the strand: `take` runs on the strand
// and returns what reads (a function that keeps the store alive), then
// `read(taken)` runs on a reader thread and its Status finishes the call, once
// the read's place at the reader is given back. The brain only hands a
// pointer over, and gRPC's threads never wait for a read.
template <typename Take, typename Read>
grpc::ServerUnaryReactor* OffStrand(const ServiceDeps& d, StoreReader* reader,
                                    grpc::CallbackServerContext* ctx, Role role,
                                    Take take, Read read) {
  return OnStrandDeferred(d, ctx, role, [reader, take, read](Done done) {
    Status queued =
        reader->Post([taken = take(), read, done](const StoreReader::Release& release) {
          Status answer = read(taken);
          release();
          done(std::move(answer));
        });
    if (!queued.ok()) done(queued);
  });
}

inline void FillEpisode(const StoredEpisode& e, v1::EpisodeSummary* out) {
  out->set_id(e.id);
  out->set_steps(static_cast<uint32_t>(e.transitions));
  out->set_outcome(static_cast<v1::Outcome>(e.outcome));
  out->set_finished(e.finished);
  out->set_mode(e.mode);
  out->set_start_micros(e.start_micros);
  out->set_end_micros(e.end_micros);
}

// Each service, made for MakeServices (services.cc); the stream limiter is
// shared by the services that open long-lived streams, the reader by those
// that read the store for viewers.
std::unique_ptr<grpc::Service> MakeRobotLinkService(
    const ServiceDeps& deps, std::shared_ptr<StreamLimiter> streams);
std::unique_ptr<grpc::Service> MakeTeleopService(const ServiceDeps& deps,
                                                 std::shared_ptr<StreamLimiter> streams);
std::unique_ptr<grpc::Service> MakeControlService(const ServiceDeps& deps,
                                                  std::shared_ptr<StoreReader> reader);
std::unique_ptr<grpc::Service> MakePolicyService(const ServiceDeps& deps,
                                                 std::shared_ptr<StoreReader> reader);
std::unique_ptr<grpc::Service> MakeEventsService(const ServiceDeps& deps,
                                                 std::shared_ptr<StreamLimiter> streams);

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_SERVICE_CALLS_H_
