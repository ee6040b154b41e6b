// LearnerDriver: how the brain changes its learner. Every event that changes
// what the learner knows goes through here, so a driver backed by the
// experience store can log each one (the log is the truth); reads go straight
// to learner().
//
// Not thread-safe: the brain's strand owns a driver.
#ifndef AIBO_SERVER_LEARNER_DRIVER_H_
#define AIBO_SERVER_LEARNER_DRIVER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>

#include "common/status.h"
#include "server/learning/learner_config.h"

namespace aibo::server {

class LearnerDriver {
 public:
  virtual ~LearnerDriver() = default;

  // For reads (Q-values, Explain, the reward model). Changing the learner
  // through this reference bypasses the log; only the driver's methods may.
  virtual learning::Learner& learner() = 0;

  // As the Learner methods of the same names (see learner.h).
  virtual StatusOr<learning::StepResult> Observe(std::span<const double> raw) = 0;
  virtual Status ChooseInto(learning::Choice* choice) = 0;
  virtual Status Act(learning::ActionId action, learning::ActionSource source) = 0;
  virtual StatusOr<learning::FeedbackResult> Feedback(bool positive) = 0;
  virtual void EndEpisode(learning::Outcome outcome) = 0;
  virtual void Interrupt() = 0;
  virtual Status RemoveRewardEntry(uint64_t id) = 0;
  // Live parameter changes; FAILED_PRECONDITION where the driver cannot make
  // them (a logged learner whose log has no record for them).
  virtual Status SetParams(const learning::LearnerConfig& next) = 0;
  virtual void SetMode(std::string_view mode) = 0;

  // Writes a snapshot of the learner; returns its id.
  virtual StatusOr<uint64_t> Snapshot() = 0;
  // Waits until every event so far is durable.
  virtual Status Flush() = 0;
  // "ok", "none" (nothing is stored) or the store's error.
  virtual std::string Health() const = 0;
};

// A driver without a store: events change the learner and are not kept.
StatusOr<std::unique_ptr<LearnerDriver>> MakeUnrecordedDriver(
    const learning::LearnerConfig& config, const learning::LearnerOptions& options);

using DriverFactory = std::function<StatusOr<std::unique_ptr<LearnerDriver>>(
    const learning::LearnerConfig&, const learning::LearnerOptions&)>;

}  // namespace aibo::server

#endif  // AIBO_SERVER_LEARNER_DRIVER_H_
