#include "clients/joy/teleop_session.h"

#include <grpcpp/grpcpp.h>

#include <cstdio>
#include <map>
#include <optional>
#include <thread>

#include "aibo/v1/teleop.grpc.pb.h"
#include "clients/common/aibod_channel.h"
#include "common/grpc_status.h"
#include "common/mutex.h"

namespace aibo::joy {
namespace {

namespace v1 = aibo::v1;
using Clock = std::chrono::steady_clock;

std::string RewardKindName(v1::RewardKind k) {
  switch (k) {
    case v1::REWARD_KIND_REMOTE_CONTROL:
      return "remote control";
    case v1::REWARD_KIND_POSITIVE_FINAL:
      return "positive final state";
    case v1::REWARD_KIND_NEGATIVE_FINAL:
      return "negative final state";
    default:
      return "none";
  }
}

std::string Signed(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%+.2f", v);
  return buf;
}

std::string Chooser(v1::ActionSource s) {
  switch (s) {
    case v1::ACTION_SOURCE_PERSON:
      return "chosen by you";
    case v1::ACTION_SOURCE_POLICY:
      return "chosen by the policy";
    default:
      return "chosen by an unknown source";
  }
}

// "stopped (abandoned command 12, dropped a queued command)".
std::string StoppedLine(const v1::TeleopUpdate::Stopped& s) {
  std::string line = s.command_id() != 0
                         ? "stopped (abandoned command " + std::to_string(s.command_id())
                         : std::string("stopped (the robot was idle");
  if (s.dropped_queued()) line += ", dropped a queued command";
  return line + ")";
}

}  // namespace

struct TeleopSession::Impl {
  explicit Impl(TeleopSessionOptions o)
      : options(std::move(o)),
        // gRPC's own reconnect backoff would grow to 2 min; held to
        // retry_interval, a lease is taken again soon after aibod is back.
        channel(clients::MakeAibodChannel(
            options.aibod,
            std::min(options.retry_interval, std::chrono::milliseconds(100)),
            options.retry_interval)),
        stub(v1::Teleop::NewStub(channel)) {}

  // `every_time`: print even a repeat (each stop is news to the person).
  void Print(const std::string& line, bool every_time = false) {
    MutexLock lock(&print_mu);
    // A repeat (autorepeat queueing) says nothing new.
    if (line == last_line && !every_time) return;
    last_line = line;
    if (options.print) options.print(line);
  }

  // REQUIRES: a stream open.
  bool WriteLocked(v1::TeleopRequest* r, const std::string& what) REQUIRES(mu) {
    r->set_seq(++seq);
    sent[r->seq()] = what;
    if (sent.size() > 256) sent.erase(sent.begin());
    last_sent = Clock::now();
    return stream->Write(*r);
  }

  bool SendLocked(const Intent& intent) REQUIRES(mu) {
    v1::TeleopRequest r;
    switch (intent.kind) {
      case IntentKind::kAction:
        r.set_command(intent.action);
        break;
      case IntentKind::kStop:
        r.mutable_stop();
        break;
      case IntentKind::kPraise:
        r.mutable_praise();
        break;
      case IntentKind::kScold:
        r.mutable_scold();
        break;
      case IntentKind::kEpisodeDone:
        r.mutable_episode_done();
        break;
      case IntentKind::kQuit:
        return true;
    }
    return WriteLocked(&r, IntentName(intent));
  }

  void Run() {
    std::string last_problem;
    for (;;) {
      auto ctx = std::make_unique<grpc::ClientContext>();
      options.aibod.Authorize(ctx.get());
      {
        MutexLock lock(&mu);
        if (closing) break;
      }
      // Not under mu: starting the call may wait for the connection.
      auto call = stub->Drive(ctx.get());
      // This thread alone replaces and resets `stream`, so it reads through
      // the call without mu while others write under it.
      auto* const reading = call.get();
      {
        MutexLock lock(&mu);
        if (closing) ctx->TryCancel();  // Close came meanwhile: end at once
        context = ctx.get();
        stream = std::move(call);
        writes_done = false;
      }
      v1::TeleopUpdate u;
      while (reading->Read(&u)) Handle(u, &last_problem);
      {
        MutexLock lock(&mu);
        holding = false;
        context = nullptr;
        cv.SignalAll();  // a Close waiting for its stop's answer
      }
      const grpc::Status s = reading->Finish();
      {
        MutexLock lock(&mu);
        stream.reset();
      }
      if (!Report(s, &last_problem)) break;
      // Waiting on the channel, not sleeping, lets the reconnection finish.
      if (!clients::WaitToRetry(*channel, options.retry_interval, [this] {
            MutexLock lock(&mu);
            return closing;
          })) {
        break;
      }
    }
    MutexLock lock(&mu);
    finished = true;
    cv.SignalAll();
  }

  std::string What(uint64_t seq) {
    MutexLock lock(&mu);
    auto it = sent.find(seq);
    return it == sent.end() ? "a request" : it->second;
  }

  void Handle(const v1::TeleopUpdate& u, std::string* last_problem) {
    Show(u, last_problem);
    // After showing it, so the closing stop's answer is on screen before
    // aibo-joy exits.
    if (u.has_stopped() || u.has_rejected()) {
      MutexLock lock(&mu);
      if (awaiting != 0 && u.seq() == awaiting) {
        awaiting = 0;
        cv.SignalAll();
      }
    }
  }

  void Show(const v1::TeleopUpdate& u, std::string* last_problem) {
    switch (u.kind_case()) {
      case v1::TeleopUpdate::kAccepted: {
        {
          MutexLock lock(&mu);
          holding = true;
          lease_timeout = std::chrono::milliseconds(u.accepted().lease_timeout_ms());
          last_sent = Clock::now();
        }
        last_problem->clear();
        Print("holding the teleop lease of aibod at " + options.aibod.address() +
              " (lease timeout " + std::to_string(u.accepted().lease_timeout_ms()) +
              " ms)");
        break;
      }
      case v1::TeleopUpdate::kAction: {
        const auto& a = u.action();
        Print("robot: " + a.action().name() + ", " + Chooser(a.source()) + " (command " +
              std::to_string(a.command_id()) + ")");
        break;
      }
      case v1::TeleopUpdate::kStep: {
        const auto& s = u.step();
        if (s.episode() != episode) {
          episode = s.episode();
          episode_reward = 0;
        }
        episode_reward += s.reward();
        std::string line = "step " + std::to_string(s.step()) + " of episode " +
                           std::to_string(s.episode()) + ": state " +
                           std::to_string(s.state()) + " after " + s.action().name() +
                           "; reward " + Signed(s.reward()) + " (" +
                           RewardKindName(s.reward_kind()) + "), episode total " +
                           Signed(episode_reward);
        if (s.episode_ended()) line += "; the episode ended";
        Print(line);
        break;
      }
      case v1::TeleopUpdate::kFeedback: {
        const auto& f = u.feedback();
        if (f.ending()) {
          // It came right after the robot ended an episode itself.
          Print("feedback judged the ending of episode " + std::to_string(f.episode()) +
                ", which the robot ended itself: state " + std::to_string(f.state()) +
                " is now a " + RewardKindName(f.verdict()) + " (reward entry " +
                std::to_string(f.reward_entry()) + "); the running episode goes on");
        } else if (f.reward_entry() == 0) {
          // skip_revisited_finals: the episode had passed this state before.
          Print("feedback learnt: episode " + std::to_string(f.episode()) +
                " ended; state " + std::to_string(f.state()) +
                " was reached earlier in it, so it is not stored as a final state");
        } else {
          Print("feedback recorded: state " + std::to_string(f.state()) + " of episode " +
                std::to_string(f.episode()) + " is a " + RewardKindName(f.verdict()) +
                " (reward entry " + std::to_string(f.reward_entry()) + ")");
        }
        break;
      }
      case v1::TeleopUpdate::kRejected:
        Print("aibod refused " + What(u.seq()) + ": " + u.rejected().message());
        break;
      case v1::TeleopUpdate::kStopped:
        Print(StoppedLine(u.stopped()), /*every_time=*/true);
        break;
      case v1::TeleopUpdate::kQueued:
        Print("queued: " + u.queued().action().name() +
              " (runs once the robot has finished its action, or at the new "
              "episode's first frame)");
        break;
      case v1::TeleopUpdate::KIND_NOT_SET:
        break;
    }
  }

  // Says why the stream ended; false when trying again is pointless.
  bool Report(const grpc::Status& s, std::string* last_problem) {
    {
      MutexLock lock(&mu);
      if (closing) return false;
    }
    std::string problem;
    bool more = true;
    const std::string retry =
        "; trying again every " + std::to_string(options.retry_interval.count()) + " ms";
    switch (s.error_code()) {
      case grpc::StatusCode::OK:
        problem = "aibod ended the teleop stream" + retry;
        break;
      case grpc::StatusCode::FAILED_PRECONDITION:
        problem = "cannot drive: " + s.error_message() + retry;
        break;
      case grpc::StatusCode::ABORTED:
        problem = "lost the teleop lease: " + s.error_message() + retry;
        break;
      case grpc::StatusCode::UNAVAILABLE: {
        const std::string advice = options.aibod.Advice(s);
        problem = "aibod at " + options.aibod.address() + " is unavailable (" +
                  s.error_message() + ")" + (advice.empty() ? "" : "; " + advice) + retry;
        break;
      }
      case grpc::StatusCode::UNAUTHENTICATED:
      case grpc::StatusCode::PERMISSION_DENIED: {
        const std::string m = "aibod refused this client: " + s.error_message() +
                              " (pass --token-file FILE, or set AIBO_TOKEN_FILE, naming "
                              "a file that holds an "
                              "operator token)";
        MutexLock lock(&mu);
        fatal = FromGrpcStatus(grpc::Status(s.error_code(), m));
        more = false;
        problem = m;
        break;
      }
      default:
        problem = "the teleop stream ended: " + s.error_message() + retry;
        break;
    }
    if (problem != *last_problem) Print(problem);
    *last_problem = problem;
    return more;
  }

  const TeleopSessionOptions options;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Teleop::Stub> stub;

  mutable Mutex mu;
  CondVar cv;
  grpc::ClientContext* context GUARDED_BY(mu) = nullptr;
  std::unique_ptr<grpc::ClientReaderWriter<v1::TeleopRequest, v1::TeleopUpdate>> stream
      GUARDED_BY(mu);  // for writes; the reader thread reads
  bool holding GUARDED_BY(mu) = false;
  bool writes_done GUARDED_BY(mu) = false;
  bool closing GUARDED_BY(mu) = false;
  bool finished GUARDED_BY(mu) = false;
  Status fatal GUARDED_BY(mu);
  uint64_t seq GUARDED_BY(mu) = 0;
  uint64_t awaiting GUARDED_BY(mu) = 0;  // the closing stop, until answered
  std::map<uint64_t, std::string> sent GUARDED_BY(mu);  // seq -> what it asked
  Clock::time_point last_sent GUARDED_BY(mu){};
  std::chrono::milliseconds lease_timeout GUARDED_BY(mu){500};

  // The reader thread's own.
  uint64_t episode = 0;
  double episode_reward = 0;

  Mutex print_mu;
  std::string last_line GUARDED_BY(print_mu);

  std::thread reader;
  bool started = false;
  bool closed = false;
};

TeleopSession::TeleopSession(TeleopSessionOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {}

TeleopSession::~TeleopSession() { Close(false); }

void TeleopSession::Start() {
  if (impl_->started) return;
  impl_->started = true;
  impl_->reader = std::thread([this] { impl_->Run(); });
}

bool TeleopSession::Send(const Intent& intent) {
  if (intent.kind == IntentKind::kQuit) return true;
  {
    MutexLock lock(&impl_->mu);
    if (impl_->holding && !impl_->writes_done) return impl_->SendLocked(intent);
  }
  impl_->Print("not sent (no teleop lease): " + IntentName(intent));
  return false;
}

void TeleopSession::KeepAlive() {
  MutexLock lock(&impl_->mu);
  if (!impl_->holding || impl_->writes_done) return;
  if (Clock::now() - impl_->last_sent < impl_->lease_timeout / 3) return;
  v1::TeleopRequest r;
  r.mutable_heartbeat();
  impl_->WriteLocked(&r, "a heartbeat");
}

bool TeleopSession::holding() const {
  MutexLock lock(&impl_->mu);
  return impl_->holding;
}

Status TeleopSession::fatal() const {
  MutexLock lock(&impl_->mu);
  return impl_->fatal;
}

void TeleopSession::Close(bool stop) {
  if (impl_->closed) return;
  impl_->closed = true;
  {
    MutexLock lock(&impl_->mu);
    impl_->closing = true;
    if (impl_->stream != nullptr && impl_->context != nullptr && !impl_->writes_done) {
      if (stop && impl_->holding) {
        // Wait for aibod's answer, so the robot has stopped and the person
        // sees it before the stream ends.
        Intent i;
        i.kind = IntentKind::kStop;
        i.source = "leaving";
        if (impl_->SendLocked(i)) {
          impl_->awaiting = impl_->seq;
          impl_->cv.WaitFor(&impl_->mu, std::chrono::seconds(2),
                            [this]() REQUIRES(impl_->mu) {
                              return impl_->awaiting == 0 || !impl_->holding;
                            });
          impl_->awaiting = 0;
        }
      }
      impl_->writes_done = true;
      impl_->stream->WritesDone();
    }
    impl_->cv.SignalAll();
    if (impl_->started &&
        !impl_->cv.WaitFor(&impl_->mu, std::chrono::seconds(2),
                           [this]() REQUIRES(impl_->mu) { return impl_->finished; })) {
      if (impl_->context != nullptr) impl_->context->TryCancel();
    }
  }
  if (impl_->reader.joinable()) impl_->reader.join();
}

}  // namespace aibo::joy
