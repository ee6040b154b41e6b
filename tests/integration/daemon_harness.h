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

// A fresh directory /tmp/<prefix>-XXXXXX, removed with all in it when the
// TempDir goes (also when a test fails part way).
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "aibod-test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }
  // path()/name
  std::string Path(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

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
  const std::string& state_dir() const { return dir_.path(); }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  // The Unix socket aibod listens on by default: "unix:<state dir>/aibod.sock".
  const std::string& local_socket() const { return local_socket_; }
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
  // The process id; 0 once stopped.
  pid_t pid() const { return child_ ? child_->pid() : 0; }

 private:
  TempDir dir_;
  std::string config_;
  std::unique_ptr<ChildProcess> child_;  // null once stopped or when it never started
  int port_ = 0;
  int metrics_port_ = 0;
  std::string local_socket_;
  std::shared_ptr<grpc::Channel> channel_;
};

// One plain HTTP/1.1 GET of `path` on 127.0.0.1:`port` (e.g. /metrics): the
// whole response, headers included; empty when it cannot connect.
std::string HttpGet(int port, const std::string& path);

// The value of the first /metrics sample line of `daemon` starting with
// `sample` ("aibo_dropped_streams_total{stream=\"robot_link\"}"); -1 when absent.
long MetricValue(const Daemon& daemon, const std::string& sample);

// The whole of the file at `path`; empty when it cannot be read.
std::string ReadText(const std::string& path);

// Polls `done` every 50 ms until it holds or `timeout` passes; its last answer.
bool WaitUntil(const std::function<bool()>& done, std::chrono::milliseconds timeout);

// Options whose [limits] table is `limits` ("max_streams = 4\n").
DaemonOptions WithLimits(const std::string& limits);

// Starts `bin` with `args`, stdout piped when asked; null (and a test
// failure) when it could not.
std::unique_ptr<ChildProcess> SpawnProgram(const std::string& bin,
                                           std::vector<std::string> args,
                                           bool pipe_stdout = false);

// Adds `authorization: Bearer token` when token is non-empty.
void SetToken(grpc::ClientContext* ctx, const std::string& token);

// The Control calls every test makes, with `token` when given.
grpc::Status SetModeOn(aibo::v1::Control::Stub* control, const std::string& mode,
                       const std::string& token = "",
                       aibo::v1::ModeReply* reply = nullptr);
// EXPECTs the call to succeed.
aibo::v1::StatusReply StatusOf(aibo::v1::Control::Stub* control,
                               const std::string& token = "");

// The bidirectional call `Open` of `Service` (e.g. &Teleop::Stub::Drive) made
// by a fake peer: a thread of its own reads what the server sends into `inbox`;
// sends may come from any thread; the final status is kept once the server has
// ended the stream.
template <typename Service, typename Request, typename Reply,
          std::unique_ptr<grpc::ClientReaderWriter<Request, Reply>> (
              Service::Stub::*Open)(grpc::ClientContext*)>
class FakeStream {
 public:
  // Starts the call, with `token` when given.
  explicit FakeStream(const std::shared_ptr<grpc::Channel>& channel,
                      const std::string& token = "")
      : stub_(Service::NewStub(channel)) {
    SetToken(&ctx_, token);
    stream_ = (stub_.get()->*Open)(&ctx_);
    reader_ = std::thread([this] {
      Reply r;
      while (stream_->Read(&r)) inbox.Push(r);
      const grpc::Status s = stream_->Finish();
      std::lock_guard<std::mutex> lock(status_mu_);
      final_status_ = s;
      status_cv_.notify_all();
    });
  }
  ~FakeStream() {
    ctx_.TryCancel();
    reader_.join();
  }

  void Send(const Request& r) {
    std::lock_guard<std::mutex> lock(write_mu_);
    stream_->Write(r);
  }
  std::optional<Reply> Next(const std::function<bool(const Reply&)>& pred) {
    return inbox.WaitFor(pred);
  }
  // Tells the server nothing more is coming, then WaitFinish().
  grpc::Status Close() {
    {
      std::lock_guard<std::mutex> lock(write_mu_);
      stream_->WritesDone();
    }
    return WaitFinish();
  }
  // Waits (up to 10 s) for the server to end the stream; returns its status.
  grpc::Status WaitFinish() {
    std::unique_lock<std::mutex> lock(status_mu_);
    if (!status_cv_.wait_for(lock, std::chrono::seconds(10),
                             [this] { return final_status_.has_value(); })) {
      return grpc::Status(grpc::StatusCode::UNKNOWN, "the server never ended the stream");
    }
    return *final_status_;
  }
  void Cancel() { ctx_.TryCancel(); }

 private:
  std::unique_ptr<typename Service::Stub> stub_;
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReaderWriter<Request, Reply>> stream_;
  std::mutex write_mu_;
  std::mutex status_mu_;
  std::condition_variable status_cv_;
  std::optional<grpc::Status> final_status_;
  std::thread reader_;

 public:
  Inbox<Reply> inbox;
};

// The robot link as rcode-bridge holds it.
class FakeRobot
    : public FakeStream<aibo::v1::RobotLink, aibo::v1::BridgeMessage,
                        aibo::v1::RobotCommand, &aibo::v1::RobotLink::Stub::Connect> {
 public:
  using FakeStream::FakeStream;
  void Frame(int pink_ball, int distance, uint64_t seq = 0);
  void Finished(uint64_t command_id);
  std::optional<aibo::v1::RobotCommand> NextAction();
};

// A person's remote control.
class FakeTeleop
    : public FakeStream<aibo::v1::Teleop, aibo::v1::TeleopRequest, aibo::v1::TeleopUpdate,
                        &aibo::v1::Teleop::Stub::Drive> {
 public:
  using FakeStream::FakeStream;
  void Command(int action_id, uint64_t seq);
  void Praise(uint64_t seq);
  void Scold(uint64_t seq);
  void Heartbeat();
  void Stop(uint64_t seq);

 private:
  // Sends a request with `seq`, filled in by `fill`.
  void Send(uint64_t seq, const std::function<void(aibo::v1::TeleopRequest*)>& fill);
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
