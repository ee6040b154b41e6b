// MetricsHttpServer: serves GET /metrics (Prometheus text format) on its own
// port, on its own thread. Start/Stop from one thread.
#ifndef AIBO_SERVER_DETAIL_METRICS_HTTP_H_
#define AIBO_SERVER_DETAIL_METRICS_HTTP_H_

#include <functional>
#include <memory>
#include <string>

#include "common/status.h"

namespace aibo::server::detail {

class MetricsHttpServer {
 public:
  explicit MetricsHttpServer(std::function<std::string()> render);
  ~MetricsHttpServer();
  // Binds "host:port" (port 0 picks one); returns the bound port.
  StatusOr<int> Start(const std::string& address);
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aibo::server::detail

#endif  // AIBO_SERVER_DETAIL_METRICS_HTTP_H_
