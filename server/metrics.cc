#include "server/metrics.h"

#include <cstdio>

namespace aibo::server {
namespace {

void Counter(const std::string& name, const std::string& help, const std::string& labels,
             uint64_t v, bool header, std::string* out) {
  if (header) {
    *out += "# HELP " + name + " " + help + "\n# TYPE " + name + " counter\n";
  }
  *out +=
      name + (labels.empty() ? "" : "{" + labels + "}") + " " + std::to_string(v) + "\n";
}

void Gauge(const std::string& name, const std::string& help, uint64_t v,
           std::string* out) {
  *out += "# HELP " + name + " " + help + "\n# TYPE " + name + " gauge\n" + name + " " +
          std::to_string(v) + "\n";
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

void Histogram::Observe(double seconds) {
  size_t i = 0;
  while (i < kBounds.size() && seconds > kBounds[i]) ++i;
  buckets_[i].fetch_add(1, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  sum_nanos_.fetch_add(static_cast<uint64_t>(seconds * 1e9), std::memory_order_relaxed);
}

void Histogram::Render(const std::string& name, const std::string& help,
                       std::string* out) const {
  *out += "# HELP " + name + " " + help + "\n# TYPE " + name + " histogram\n";
  uint64_t cumulative = 0;
  for (size_t i = 0; i < kBounds.size(); ++i) {
    cumulative += buckets_[i].load(std::memory_order_relaxed);
    *out += name + "_bucket{le=\"" + Num(kBounds[i]) + "\"} " +
            std::to_string(cumulative) + "\n";
  }
  cumulative += buckets_[kBounds.size()].load(std::memory_order_relaxed);
  *out += name + "_bucket{le=\"+Inf\"} " + std::to_string(cumulative) + "\n";
  *out += name + "_sum " + Num(static_cast<double>(sum_nanos_.load()) / 1e9) + "\n";
  *out += name + "_count " + std::to_string(count_.load()) + "\n";
}

std::string Metrics::RenderPrometheus() const {
  std::string out;
  Counter("aibo_steps_total", "Transitions learnt.", "", steps.load(), true, &out);
  Counter("aibo_actions_total", "Actions sent to the robot, by who chose them.",
          "source=\"policy\"", actions_policy.load(), true, &out);
  Counter("aibo_actions_total", "", "source=\"person\"", actions_person.load(), false,
          &out);
  Counter("aibo_rewards_total", "Rewards given, by kind.", "kind=\"remote_control\"",
          rewards_remote_control.load(), true, &out);
  Counter("aibo_rewards_total", "", "kind=\"positive_final\"", rewards_positive.load(),
          false, &out);
  Counter("aibo_rewards_total", "", "kind=\"negative_final\"", rewards_negative.load(),
          false, &out);
  Counter("aibo_episodes_total", "Episodes ended, by outcome.", "outcome=\"success\"",
          episodes_success.load(), true, &out);
  Counter("aibo_episodes_total", "", "outcome=\"failure\"", episodes_failure.load(),
          false, &out);
  Counter("aibo_episodes_total", "", "outcome=\"aborted\"", episodes_aborted.load(),
          false, &out);
  Counter("aibo_action_timeouts_total",
          "Action commands the robot did not finish in time.", "", action_timeouts.load(),
          true, &out);
  Counter("aibo_rejected_frames_total", "Sensor frames refused as malformed.", "",
          rejected_frames.load(), true, &out);
  Counter("aibo_dropped_events_total", "Events dropped from slow subscribers' queues.",
          "", dropped_events ? dropped_events() : 0, true, &out);
  Counter("aibo_dropped_streams_total",
          "Streams cancelled because their client stopped reading.",
          "stream=\"robot_link\"", dropped_robot_links.load(), true, &out);
  Counter("aibo_dropped_streams_total", "", "stream=\"teleop\"", dropped_teleops.load(),
          false, &out);
  Counter("aibo_dropped_streams_total", "", "stream=\"events\"",
          stalled_subscribers ? stalled_subscribers() : 0, false, &out);
  Counter("aibo_refused_streams_total",
          "Streams refused at limits.max_streams_per_peer or limits.max_streams.", "",
          refused_streams.load(), true, &out);
  Counter("aibo_refused_store_reads_total",
          "Store reads refused at limits.store_reader_queue, or exports past "
          "limits.store_reader_threads but one.",
          "", refused_store_reads.load(), true, &out);
  Counter("aibo_shed_connections_total",
          "Connections closed at accept because file descriptors ran short.",
          "listener=\"grpc\"", shed_connections_grpc.load(), true, &out);
  Counter("aibo_shed_connections_total", "", "listener=\"local\"",
          shed_connections_local.load(), false, &out);
  Counter("aibo_shed_connections_total", "", "listener=\"metrics\"",
          shed_connections_metrics.load(), false, &out);
  Counter("aibo_store_rebuilds_total",
          "Rebuilds of the learner from the log after a failed store commit.", "",
          store_rebuilds.load(), true, &out);
  Gauge("aibo_store_salvaged_records",
        "Damaged log records skipped by a --salvage recovery.",
        store_salvaged_records.load(), &out);
  Gauge("aibo_store_read_only", "1 when the experience store opened read-only.",
        store_read_only.load(), &out);
  Gauge("aibo_event_subscribers", "Events subscribers attached.",
        subscribers ? subscribers() : 0, &out);
  step_latency.Render("aibo_step_latency_seconds",
                      "Sensor frame in to next action command out, in the brain.", &out);
  store_append.Render(
      "aibo_store_append_seconds",
      "Observe of one frame, including handing its record to the store writer.", &out);
  return out;
}

}  // namespace aibo::server
