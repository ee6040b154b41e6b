// The Policy service: the learnt values and the greedy policy, read on the
// brain's strand.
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
using detail::Done;
using detail::FillEpisode;
using detail::OffStrand;
using detail::OnStrand;
using detail::OnStrandDeferred;

// --- Policy ---

class PolicyService final : public v1::Policy::CallbackService {
 public:
  PolicyService(ServiceDeps d, std::shared_ptr<StoreReader> reader)
      : d_(d), reader_(std::move(reader)) {}

  grpc::ServerUnaryReactor* Query(grpc::CallbackServerContext* ctx,
                                  const v1::PolicyQuery* query,
                                  v1::PolicyAnswer* answer) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, query, answer] {
      AIBO_ASSIGN_OR_RETURN(PolicyAnswer a, d_.brain->Query(FromProto(*query)));
      ToProto(a, answer);
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* ListRewardEntries(
      grpc::CallbackServerContext* ctx, const v1::ListRewardEntriesRequest*,
      v1::ListRewardEntriesReply* reply) override {
    return OnStrand(d_, ctx, Role::kViewer, [this, reply] {
      for (const RewardEntryInfo& e : d_.brain->RewardEntries()) {
        ToProto(e, reply->add_entries());
      }
      return Status::Ok();
    });
  }
  grpc::ServerUnaryReactor* DeleteRewardEntry(grpc::CallbackServerContext* ctx,
                                              const v1::DeleteRewardEntryRequest* request,
                                              v1::DeleteRewardEntryReply*) override {
    return OnStrandDeferred(d_, ctx, Role::kOperator, [this, request](Done done) {
      Status s = d_.brain->DeleteRewardEntry(request->id(), done);
      if (!s.ok()) done(s);
    });
  }
  grpc::ServerUnaryReactor* ListAmbiguities(grpc::CallbackServerContext* ctx,
                                            const v1::ListAmbiguitiesRequest*,
                                            v1::ListAmbiguitiesReply* reply) override {
    // The query (with copies of the reward model and state space) is taken
    // on the strand; the whole log is read on a reader thread.
    return OffStrand(
        d_, reader_.get(), ctx, Role::kViewer, [this] { return d_.brain->Ambiguities(); },
        [reply](const StatusOr<Brain::AmbiguityQuery>& query) -> Status {
          if (!query.ok()) return query.status();
          AIBO_ASSIGN_OR_RETURN(AmbiguityList list, (*query)());
          ToProto(list, reply);
          return Status::Ok();
        });
  }
  grpc::ServerUnaryReactor* ListEpisodes(grpc::CallbackServerContext* ctx,
                                         const v1::ListEpisodesRequest*,
                                         v1::ListEpisodesReply* reply) override {
    return OffStrand(
        d_, reader_.get(), ctx, Role::kViewer, [this] { return d_.brain->Episodes(); },
        [reply](const EpisodesFn& episodes) -> Status {
          AIBO_ASSIGN_OR_RETURN(std::vector<StoredEpisode> all, episodes());
          for (const StoredEpisode& e : all) FillEpisode(e, reply->add_episodes());
          return Status::Ok();
        });
  }
  grpc::ServerUnaryReactor* GetEpisode(grpc::CallbackServerContext* ctx,
                                       const v1::GetEpisodeRequest* request,
                                       v1::Episode* reply) override {
    return OffStrand(
        d_, reader_.get(), ctx, Role::kViewer, [this] { return d_.brain->Episodes(); },
        [request, reply](const EpisodesFn& episodes) -> Status {
          const std::string name = "id: episode " + std::to_string(request->id());
          StatusOr<std::vector<StoredEpisode>> all = episodes();
          if (!all.ok())
            return Status(all.status().code(), name + ": " + all.status().message());
          for (const StoredEpisode& e : *all) {
            if (e.id == request->id()) {
              FillEpisode(e, reply->mutable_summary());
              return Status::Ok();
            }
          }
          return NotFoundError(name + " is not in the log");
        });
  }
  grpc::ServerUnaryReactor* DeleteEpisode(grpc::CallbackServerContext* ctx,
                                          const v1::DeleteEpisodeRequest* request,
                                          v1::DeleteEpisodeReply*) override {
    // Blocks the strand while the learner is re-derived without the episode.
    return OnStrand(d_, ctx, Role::kOperator,
                    [this, request] { return d_.brain->DeleteEpisode(request->id()); });
  }

 private:
  ServiceDeps d_;
  std::shared_ptr<StoreReader> reader_;
};

}  // namespace

std::unique_ptr<grpc::Service> detail::MakePolicyService(
    const ServiceDeps& deps, std::shared_ptr<StoreReader> reader) {
  return std::make_unique<PolicyService>(deps, std::move(reader));
}

}  // namespace aibo::server
