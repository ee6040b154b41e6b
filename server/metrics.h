// Metrics: the daemon's counters and histograms, rendered in the Prometheus
// text format for /metrics.
//
// Thread-safe: every field is atomic; increment from any thread.
#ifndef AIBO_SERVER_METRICS_H_
#define AIBO_SERVER_METRICS_H_

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

namespace aibo::server {

// A fixed-bucket latency histogram in seconds.
class Histogram {
 public:
  static constexpr std::array<double, 12> kBounds = {25e-6,  50e-6, 100e-6, 250e-6,
                                                     500e-6, 1e-3,  2.5e-3, 5e-3,
                                                     10e-3,  25e-3, 100e-3, 1.0};
  void Observe(double seconds);
  // Appends the histogram's exposition lines for metric `name`.
  void Render(const std::string& name, const std::string& help, std::string* out) const;

 private:
  std::array<std::atomic<uint64_t>, kBounds.size() + 1> buckets_{};
  std::atomic<uint64_t> count_{0};
  std::atomic<uint64_t> sum_nanos_{0};
};

struct Metrics {
  std::atomic<uint64_t> steps{0};
  std::atomic<uint64_t> actions_policy{0};
  std::atomic<uint64_t> actions_person{0};
  std::atomic<uint64_t> rewards_remote_control{0};
  std::atomic<uint64_t> rewards_positive{0};
  std::atomic<uint64_t> rewards_negative{0};
  std::atomic<uint64_t> episodes_success{0};
  std::atomic<uint64_t> episodes_failure{0};
  std::atomic<uint64_t> episodes_aborted{0};
  std::atomic<uint64_t> action_timeouts{0};
  std::atomic<uint64_t> rejected_frames{0};
  // Streams cancelled because their client stopped reading (detail/stream.h).
  std::atomic<uint64_t> dropped_robot_links{0};
  std::atomic<uint64_t> dropped_teleops{0};
  // Streams refused at the per-peer or total limit (detail/stream_limiter.h).
  std::atomic<uint64_t> refused_streams{0};
  // Viewers' store reads refused at limits.store_reader_queue (or an export
  // past the reader threads but one).
  std::atomic<uint64_t> refused_store_reads{0};
  // Connections closed at accept because descriptors ran short
  // (common/guarded_acceptor.h), per listener.
  std::atomic<uint64_t> shed_connections_grpc{0};
  std::atomic<uint64_t> shed_connections_local{0};
  std::atomic<uint64_t> shed_connections_metrics{0};
  // The experience store: rebuilds of the learner from the log after a failed
  // commit, damaged records a --salvage recovery skipped, and whether the
  // store opened read-only (1) or not (0).
  std::atomic<uint64_t> store_rebuilds{0};
  std::atomic<uint64_t> store_salvaged_records{0};
  std::atomic<uint64_t> store_read_only{0};
  Histogram step_latency;  // frame in -> learnt and next command out
  Histogram store_append;  // time handing one event to the store
  // Read at render time (the event hub owns these numbers).
  std::function<uint64_t()> subscribers;
  std::function<uint64_t()> dropped_events;
  std::function<uint64_t()> stalled_subscribers;  // Events streams dropped

  std::string RenderPrometheus() const;
};

}  // namespace aibo::server

#endif  // AIBO_SERVER_METRICS_H_
