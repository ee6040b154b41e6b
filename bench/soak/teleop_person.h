// Teleop: the soak's person, driving aibod over one Teleop stream with a
// writer and a reader thread; the public calls are thread-safe.
#ifndef AIBO_BENCH_SOAK_TELEOP_PERSON_H_
#define AIBO_BENCH_SOAK_TELEOP_PERSON_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "aibo/v1/teleop.grpc.pb.h"
#include "bench/soak/soak_common.h"
#include "learning/actions.h"

namespace aibo::soak {

// The person: a Teleop stream with a message every 1/hz s (a heartbeat, or a
// command or a judgement when it has nothing outstanding), tracking every
// command to its end.
//
// A command is acknowledged when aibod answers it Queued (it "runs as soon as
// the robot's action finishes") or ActionTaken (the robot was told, and the
// command's record committed). It is executed when the StepTaken for its
// action follows its ActionTaken: the bridge reported the robot finished it
// and the step's record committed (aibod sends StepTaken only then). A command
// is lost when it was acknowledged and not executed: after its ActionTaken the
// next ActionTaken is another's (it was interrupted; acknowledgements follow
// the log's order, so this is exact), it stays queued past `queued_limit`
// without its ActionTaken (its place was given away), the stream ends, or it
// is still outstanding 30 s after the client stopped sending. The
// client never does what abandons its own command on purpose: it judges and
// lets aibod change mode only with nothing outstanding, and never sends a
// command while one is queued, so none is replaced.
class Teleop {
 public:
  struct Stats {
    uint64_t messages = 0, late_ticks = 0, sent = 0, queued = 0, acknowledged = 0,
             executed = 0, refused = 0, lost = 0, judgements = 0, judged = 0,
             policy_actions = 0;
    std::vector<std::string> lost_why;    // the first few
    std::map<std::string, int> refusals;  // by message
    std::string ended;                    // how the stream ended early; empty if not
  };

  // `queued_limit`: how long a queued command may wait for the action ahead
  // of it (that action's timeout, and some).
  Teleop(std::shared_ptr<grpc::Channel> channel, double hz, milliseconds queued_limit)
      : queued_limit_(queued_limit),
        period_(std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(1.0 / hz))),
        stub_(v1::Teleop::NewStub(std::move(channel))),
        stream_(stub_->Drive(&ctx_)) {
    for (int id = 0; id < learning::kNumActions; ++id) {
      // A search ends only when the ball is found; the commands are ones that
      // end by themselves.
      if (id != static_cast<int>(learning::ActionId::kSearchPinkBall))
        actions_.push_back(id);
    }
    reader_ = std::thread([this] { Read(); });
    writer_ = std::thread([this] { Write(); });
  }
  ~Teleop() { Stop(); }

  // True once aibod granted the lease, within `timeout`.
  bool WaitAccepted(milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, timeout, [&] {
      return accepted_ || !stats_.ended.empty();
    }) && accepted_;
  }
  void Resume() {
    std::lock_guard<std::mutex> lock(mu_);
    commands_on_ = true;
  }
  // Stops sending commands and waits until none is outstanding; one still
  // outstanding after `timeout` is lost.
  void Settle(milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    commands_on_ = false;
    if (!cv_.wait_for(lock, timeout, [&] { return !Outstanding(); })) {
      if (pending_)
        Lose("still outstanding " + std::to_string(timeout.count()) + " ms on");
      judging_ = 0;
    }
  }
  Stats stats() {
    std::lock_guard<std::mutex> lock(mu_);
    return stats_;
  }
  void Stop() {
    stopping_.store(true);
    if (writer_.joinable()) writer_.join();
    ctx_.TryCancel();
    if (reader_.joinable()) reader_.join();
  }

 private:
  enum class Stage { kSent, kQueued, kRunning };
  struct Pending {
    uint64_t seq;
    int action;
    Stage stage;
    Clock::time_point queued_at{};
    int passed_by = 0;  // ActionTaken of other commands since it was queued
  };

  bool Outstanding() const { return pending_.has_value() || judging_ != 0; }
  void Lose(const std::string& why);

  void Write();

  void Read();

  // REQUIRES: mu_ held.
  void OnUpdate(const v1::TeleopUpdate& u);

  const milliseconds queued_limit_;
  const Clock::duration period_;
  std::vector<int> actions_;
  std::atomic<bool> stopping_{false};
  std::mutex mu_;
  std::condition_variable cv_;
  bool accepted_ = false;
  bool commands_on_ = false;
  bool judge_due_ = false;
  uint64_t judging_ = 0;  // the seq of a praise or scold not yet answered
  uint64_t judgement_count_ = 0;
  std::optional<Pending> pending_;
  Clock::time_point next_command_{};
  std::mt19937 gap_rng_{2};
  Stats stats_;
  grpc::ClientContext ctx_;
  std::unique_ptr<v1::Teleop::Stub> stub_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::TeleopRequest, v1::TeleopUpdate>> stream_;
  std::thread reader_, writer_;
};

}  // namespace aibo::soak

#endif  // AIBO_BENCH_SOAK_TELEOP_PERSON_H_
