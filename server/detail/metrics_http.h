// MetricsHttpServer: serves GET /metrics (Prometheus text format) on its own
// port, on its own thread. Its accept loop survives running out of file
// descriptors (common/guarded_acceptor.h): a connection it cannot keep is
// answered 503 and closed, and it serves again once descriptors are free.
// Start/Stop from one thread.
#ifndef AIBO_SERVER_DETAIL_METRICS_HTTP_H_
#define AIBO_SERVER_DETAIL_METRICS_HTTP_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/status.h"

namespace aibo::server::detail {

struct MetricsHttpOptions {
  int descriptor_reserve = 32;            // see GuardedAcceptorOptions
  std::atomic<uint64_t>* shed = nullptr;  // counts shed connections; may be null
};

class MetricsHttpServer {
 public:
  explicit MetricsHttpServer(std::function<std::string()> render,
                             MetricsHttpOptions options = {});
  ~MetricsHttpServer();
  // Binds "host:port" (port 0 picks one); returns the bound port.
  // INVALID_ARGUMENT for an address that does not resolve, UNAVAILABLE
  // naming the address and port when it cannot be bound.
  StatusOr<int> Start(const std::string& address);
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_METRICS_HTTP_H_
