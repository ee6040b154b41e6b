#include "server/services.h"

#include <memory>
#include <vector>

#include "server/detail/service_calls.h"
#include "server/detail/stream_limiter.h"
#include "server/metrics.h"
#include "server/store_reader.h"

namespace aibo::server {

std::vector<std::unique_ptr<grpc::Service>> MakeServices(const ServiceDeps& deps) {
  std::vector<std::unique_ptr<grpc::Service>> services;
  // One count of the long-lived streams, shared by the services that open them.
  auto streams = std::make_shared<detail::StreamLimiter>(deps.limits.max_streams_per_peer,
                                                         deps.limits.max_streams);
  services.push_back(detail::MakeRobotLinkService(deps, streams));
  services.push_back(detail::MakeTeleopService(deps, streams));
  // Viewers' store reads share one set of reader threads; the services keep
  // it, so it is joined when they go, after the server stopped.
  StoreReaderOptions reads;
  reads.threads = deps.limits.store_reader_threads;
  reads.max_waiting = static_cast<size_t>(deps.limits.store_reader_queue);
  if (deps.metrics != nullptr) reads.refused = &deps.metrics->refused_store_reads;
  auto reader = std::make_shared<StoreReader>(reads);
  services.push_back(detail::MakeControlService(deps, reader));
  services.push_back(detail::MakePolicyService(deps, reader));
  services.push_back(detail::MakeEventsService(deps, streams));
  return services;
}

}  // namespace aibo::server
