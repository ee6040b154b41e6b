// Test harness: starts the real aibod on a free loopback port with a temporary
// state directory, and fake peers (robot, teleop, events) that talk to it over
// gRPC. Each fake reads its stream on its own thread into a queue.
#ifndef AIBO_TESTS_INTEGRATION_DAEMON_HARNESS_H_
#define AIBO_TESTS_INTEGRATION_DAEMON_HARNESS_H_

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "aibo/v1/policy.grpc.pb.h"
#include "aibo/v1/robot_link.grpc.pb.h"
#include "aibo/v1/teleop.grpc.pb.h"
#include "common/child_process.h"
#include "common/inbox.h"
#include "learning/actions.h"

namespace aibo::testing {

// The wire ids of the actions the tests send, from the one catalogue.
inline constexpr int kDoNothing = static_cast<int>(learning::ActionId::kDoNothing);
inline constexpr int kSitDown = static_cast<int>(learning::ActionId::kSitDown);
inline constexpr int kWalkForward = static_cast<int>(learning::ActionId::kWalkForward);
inline constexpr int kTurnLeft = static_cast<int>(learning::ActionId::kTurnLeft);
inline constexpr int kSearchPinkBall =
    static_cast<int>(learning::ActionId::kSearchPinkBall);

struct DaemonOptions {
  std::string extra_toml;  // appended to the test config
  std::string root_toml;   // top-level keys, put before the test config's tables
  std::vector<std::string> extra_args;
  // The store's directory; empty: a fresh one inside the temporary directory.
  // A given one is kept, so a second Daemon can recover from it.
  std::string state_dir;
  // How channel() connects (and the start-up wait checks health); null:
  // plaintext. `tls_target` overrides the name the server's certificate is
  // checked against (empty: the address).
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  std::string tls_target;
  // Waits (bounded) for grpc.health.v1 to say SERVING after the port file
  // appears; false returns as soon as the port is bound (start-up tests).
  bool wait_until_serving = true;
  // --listen; clients connect to 127.0.0.1 on its port.
  std::string listen = "127.0.0.1:0";
};

// grpc.health.v1 ServingStatus values.
enum class Health { kUnknown = 0, kServing = 1, kNotServing = 2, kServiceUnknown = 3 };

// One grpc.health.v1.Health/Check of the whole server; the call's status in
// *call (its deadline: `timeout`).
std::optional<Health> CheckHealth(
    const std::shared_ptr<grpc::Channel>& channel, grpc::Status* call = nullptr,
    std::chrono::milliseconds timeout = std::chrono::seconds(5));

// A grpc.health.v1.Health/Watch of the whole server: each status it hears is
// pushed into `inbox`; `ended` is pushed the stream's final status.
class HealthWatch {
 public:
  explicit HealthWatch(const std::shared_ptr<grpc::Channel>& channel);
  ~HealthWatch();
  // The first status matching `want` (dropping others); nullopt on timeout.
  std::optional<Health> WaitFor(
      Health want, std::chrono::milliseconds timeout = std::chrono::seconds(10));

 private:
  grpc::ClientContext ctx_;
  std::thread reader_;

 public:
  Inbox<Health> inbox;
  Inbox<grpc::Status> ended;
};

class Daemon {
 public:
  // Starts aibod and waits until it serves. ASSERTs via ok().
  explicit Daemon(DaemonOptions options = {});
  ~Daemon();

  bool ok() const { return port_ > 0; }
  int port() const { return port_; }
  int metrics_port() const { return metrics_port_; }
  const std::string& state_dir() const { return dir_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }
  const std::string& config_path() const { return config_; }
  void Signal(int sig);
  // SIGTERM and wait; returns the exit code (or -signal).
  int Stop();
  // SIGKILL and wait.
  void Kill();

  // Runs aibod with args and returns its exit code (for start-up refusals).
  static int RunToExit(const std::vector<std::string>& args);
  // True while the process has not exited (reaps it when it has).
  bool running();

 private:
  std::string dir_;
  std::string config_;
  std::unique_ptr<ChildProcess> child_;  // null once stopped or when it never started
  int port_ = 0;
  int metrics_port_ = 0;
  std::shared_ptr<grpc::Channel> channel_;
};

// Adds `authorization: Bearer token` when token is non-empty.
void SetToken(grpc::ClientContext* ctx, const std::string& token);

// The Control calls every test makes, with `token` when given.
grpc::Status SetModeOn(aibo::v1::Control::Stub* control, const std::string& mode,
                       const std::string& token = "",
                       aibo::v1::ModeReply* reply = nullptr);
// EXPECTs the call to succeed.
aibo::v1::StatusReply StatusOf(aibo::v1::Control::Stub* control,
                               const std::string& token = "");

class FakeRobot {
 public:
  explicit FakeRobot(const std::shared_ptr<grpc::Channel>& channel,
                     const std::string& token = "");
  ~FakeRobot();
  void Send(const aibo::v1::BridgeMessage& m);
  void Frame(int pink_ball, int distance, uint64_t seq = 0);
  void Finished(uint64_t command_id);
  std::optional<aibo::v1::RobotCommand> NextAction();
  std::optional<aibo::v1::RobotCommand> Next(
      const std::function<bool(const aibo::v1::RobotCommand&)>& pred);
  // Closes the stream; returns its final status.
  grpc::Status Close();
  void Cancel() { ctx_.TryCancel(); }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<aibo::v1::RobotLink::Stub> stub_;
  std::unique_ptr<
      grpc::ClientReaderWriter<aibo::v1::BridgeMessage, aibo::v1::RobotCommand>>
      stream_;
  std::mutex write_mu_;
  std::thread reader_;
  bool closed_ = false;

 public:
  Inbox<aibo::v1::RobotCommand> inbox;
  std::optional<grpc::Status> final_status;  // set after the reader ends
};

class FakeTeleop {
 public:
  explicit FakeTeleop(const std::shared_ptr<grpc::Channel>& channel,
                      const std::string& token = "");
  ~FakeTeleop();
  void Command(int action_id, uint64_t seq);
  void Praise(uint64_t seq);
  void Scold(uint64_t seq);
  void Heartbeat();
  void Stop(uint64_t seq);
  std::optional<aibo::v1::TeleopUpdate> Next(
      const std::function<bool(const aibo::v1::TeleopUpdate&)>& pred);
  // Waits for the server to end the stream; returns its status.
  grpc::Status WaitFinish();
  void Cancel() { ctx_.TryCancel(); }

 private:
  void Send(const aibo::v1::TeleopRequest& r);
  grpc::ClientContext ctx_;
  std::unique_ptr<aibo::v1::Teleop::Stub> stub_;
  std::unique_ptr<
      grpc::ClientReaderWriter<aibo::v1::TeleopRequest, aibo::v1::TeleopUpdate>>
      stream_;
  std::mutex write_mu_;
  std::thread reader_;
  std::mutex status_mu_;
  std::condition_variable status_cv_;
  std::optional<grpc::Status> final_status_;

 public:
  Inbox<aibo::v1::TeleopUpdate> inbox;
};

class FakeDashboard {
 public:
  explicit FakeDashboard(const std::shared_ptr<grpc::Channel>& channel,
                         bool skip_frames = false);
  ~FakeDashboard();
  std::optional<aibo::v1::Event> Next(
      const std::function<bool(const aibo::v1::Event&)>& pred);

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<aibo::v1::Events::Stub> stub_;
  std::unique_ptr<grpc::ClientReader<aibo::v1::Event>> stream_;
  std::thread reader_;

 public:
  Inbox<aibo::v1::Event> inbox;
};

// One episode a person teaches and judges, in teach mode: from (no ball,
// 800 mm) the person commands `first` and the robot reaches (ball, 600 mm),
// then sit_down to (ball, `distance`), then praise or scolding (of the ending,
// when the robot ended the episode itself: give aibod a wide
// ending_feedback_ms). `frame_taken` waits until aibod has taken the first
// frame (its state event, the one without a transition). ASSERTs each answer.
void TeachSitDownAndJudge(FakeRobot& robot, FakeTeleop& teleop,
                          const std::function<bool()>& frame_taken, int first,
                          int distance, bool praise, uint64_t seq);

}  // namespace aibo::testing

#endif  // AIBO_TESTS_INTEGRATION_DAEMON_HARNESS_H_
