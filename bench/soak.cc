// soak: minutes of a busy lab through the real aibod, rcode-bridge and
// aibo-sim on loopback, and whether memory, descriptors, latency and the
// person's commands hold up over them (docs/BENCHMARKS.md).
//
// First an idle phase: the robot acting in combined mode at --frame-rate and a
// teleop client at --teleop-hz, with one measuring Events subscriber and no
// dreams. Then the soak: the same plus --subscribers Events subscribers (every
// --slow-every'th reads 10 events a second, as a stalled browser tab does), and
// every --active-s a dream: the teleop client lets its commands finish, aibod
// goes offline, dreams, and comes back to combined, as aiboctl does it.
//
// Targets (exit 1 when one is missed, 2 on bad usage or when the processes do
// not start): no teleop command lost, VmRSS of each process at the end within
// 5% of the soak's start (the first sample after the first dream), p99 frame ->
// command in aibod within 2x the idle phase's, every gap in a subscriber's event
// sequence reported as dropped, a dream installed, the processes alive and
// exiting 0. --no-timing-targets leaves out the RSS and p99 targets (the
// smoke test: a 20 s soak on a loaded machine cannot judge them).
//
// Usage: soak [--minutes 10] [--idle-s 60] [--active-s 40] [--subscribers 50]
//             [--slow-every 10] [--teleop-hz 50] [--frame-rate 30]
//             [--sim-speed 10] [--sample-s 5] [--lease-ms 2000]
//             [--action-timeout-ms 5000] [--memory-length M]
//             [--no-dreams] [--no-timing-targets] [--keep]
// SIGINT or SIGTERM ends the soak early; it still prints what it measured.
#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"
#include "aibo/v1/events.grpc.pb.h"
#include "aibo/v1/teleop.grpc.pb.h"
#include "bench/bench_process.h"
#include "common/child_process.h"
#include "learning/actions.h"
#include "tests/rcode_bridge/proc_status.h"

namespace {

namespace v1 = aibo::v1;
using Clock = std::chrono::steady_clock;
using aibo::bench::Percentile;
using std::chrono::milliseconds;

struct Options {
  double minutes = 10;
  double idle_s = 60;
  double active_s = 40;
  int subscribers = 50;
  int slow_every = 10;
  double teleop_hz = 50;
  int frame_rate = 30;
  std::string sim_speed = "10";
  double sample_s = 5;
  int lease_ms = 2000;
  int action_timeout_ms = 5000;
  int memory_length = -1;  // -1: deploy/aibod.toml's
  bool timing_targets = true;
  bool keep = false;
  bool dreams = true;
};

// Options from argv; nullopt (having said why) on a bad one.
std::optional<Options> ParseArgs(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::optional<double> {
      if (i + 1 >= argc) return std::nullopt;
      char* end = nullptr;
      const double v = std::strtod(argv[++i], &end);
      if (end == argv[i] || *end != '\0' || !(v >= 0)) return std::nullopt;
      return v;
    };
    std::optional<double> v;
    if (a == "--no-timing-targets") {
      o.timing_targets = false;
      continue;
    }
    if (a == "--keep") {
      o.keep = true;
      continue;
    }
    if (a == "--no-dreams") {
      o.dreams = false;
      continue;
    }
    if (a == "--sim-speed" && i + 1 < argc) {
      o.sim_speed = argv[++i];
      continue;
    }
    v = value();
    if (!v) {
      std::fprintf(stderr, "soak: %s needs a number >= 0\n", a.c_str());
      return std::nullopt;
    }
    if (a == "--minutes")
      o.minutes = *v;
    else if (a == "--idle-s")
      o.idle_s = *v;
    else if (a == "--active-s")
      o.active_s = std::max(1.0, *v);
    else if (a == "--subscribers")
      o.subscribers = static_cast<int>(*v);
    else if (a == "--slow-every")
      o.slow_every = static_cast<int>(*v);
    else if (a == "--teleop-hz")
      o.teleop_hz = std::max(1.0, *v);
    else if (a == "--frame-rate")
      o.frame_rate = std::max(1, static_cast<int>(*v));
    else if (a == "--sample-s")
      o.sample_s = std::max(0.5, *v);
    else if (a == "--lease-ms")
      o.lease_ms = std::max(100, static_cast<int>(*v));
    else if (a == "--action-timeout-ms")
      o.action_timeout_ms = static_cast<int>(*v);
    else if (a == "--memory-length")
      o.memory_length = static_cast<int>(*v);
    else {
      std::fprintf(stderr, "soak: unknown option %s (see the top of bench/soak.cc)\n",
                   a.c_str());
      return std::nullopt;
    }
  }
  return o;
}

int64_t NowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  in >> a >> b >> c;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f %.2f %.2f", a, b, c);
  return buf;
}

// Every client stream gets its own TCP connection, as separate dashboards do.
std::shared_ptr<grpc::Channel> OwnChannel(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

// The measuring subscriber: frame -> command as aibod's events show it. For a
// command chosen in the handling of a frame (the frame's event, then only its
// StateChanged, RewardGiven or EpisodeEnded, then the ActionChosen, with no
// sequence gap), two figures: from the frame's event stamp (aibod taking the
// frame in) to the ActionChosen's stamp (the command sent: Brain::Dispatch
// sends it before it publishes the event), and to the ActionChosen reaching
// this subscriber. Both clocks are this machine's system clock.
class LatencyProbe {
 public:
  struct Samples {
    std::vector<double> in_aibod_ms, delivered_ms;
  };
  explicit LatencyProbe(std::shared_ptr<grpc::Channel> channel)
      : stub_(v1::Events::NewStub(std::move(channel))),
        stream_(stub_->Subscribe(&ctx_, v1::SubscribeRequest())),
        thread_([this] { Run(); }) {}
  ~LatencyProbe() { Stop(); }

  // Samples go to phase `p` (0 idle, 1 soak); -1 keeps none.
  void SetPhase(int p) { phase_.store(p); }
  void Stop() {
    ctx_.TryCancel();
    if (thread_.joinable()) thread_.join();
  }
  Samples Take(int phase) {
    std::lock_guard<std::mutex> lock(mu_);
    return samples_[phase];
  }
  // Faults aibod published, by kind, with the first message of each.
  std::map<std::string, std::pair<int, std::string>> Faults() {
    std::lock_guard<std::mutex> lock(mu_);
    return faults_;
  }

 private:
  void Run() {
    v1::Event e;
    uint64_t last_seq = 0;
    int64_t frame_us = -1;
    while (stream_->Read(&e)) {
      const int64_t now = NowMicros();
      if (e.seq() != last_seq + 1 || e.dropped_before() != 0) frame_us = -1;
      last_seq = e.seq();
      if (e.has_frame()) {
        frame_us = e.time_us();
      } else if (e.has_action()) {
        const int p = phase_.load();
        if (frame_us >= 0 && p >= 0) {
          std::lock_guard<std::mutex> lock(mu_);
          samples_[p].in_aibod_ms.push_back((e.time_us() - frame_us) / 1000.0);
          samples_[p].delivered_ms.push_back((now - frame_us) / 1000.0);
        }
        frame_us = -1;
      } else if (!e.has_state() && !e.has_reward() && !e.has_episode_end()) {
        frame_us = -1;
        if (e.has_fault()) {
          std::lock_guard<std::mutex> lock(mu_);
          auto& f = faults_[e.fault().what()];
          if (f.first++ == 0) f.second = e.fault().message();
        }
      }
    }
    (void)stream_->Finish();
  }

  grpc::ClientContext ctx_;
  std::unique_ptr<v1::Events::Stub> stub_;
  std::unique_ptr<grpc::ClientReader<v1::Event>> stream_;
  std::atomic<int> phase_{-1};
  std::mutex mu_;
  Samples samples_[2];
  std::map<std::string, std::pair<int, std::string>> faults_;
  std::thread thread_;  // last: starts once the members above exist
};

// A dashboard: counts what it receives and what the stream says it dropped,
// and checks that every gap in the sequence numbers was reported as dropped.
class Subscriber {
 public:
  Subscriber(const std::string& address, bool slow)
      : slow_(slow),
        channel_(OwnChannel(address)),
        stub_(v1::Events::NewStub(channel_)),
        stream_(stub_->Subscribe(&ctx_, v1::SubscribeRequest())),
        thread_([this] { Run(); }) {}
  ~Subscriber() { Stop(); }

  void Stop() {
    stopping_.store(true);
    ctx_.TryCancel();
    if (thread_.joinable()) thread_.join();
  }
  struct Figures {
    uint64_t received, dropped, unreported;
    bool slow;
    std::string ended;  // how the stream ended before Stop(); empty if it did not
  };
  Figures figures() {
    std::lock_guard<std::mutex> lock(mu_);
    return {received_.load(), dropped_.load(), unreported_.load(), slow_, ended_};
  }

 private:
  void Run() {
    v1::Event e;
    uint64_t last = 0;
    while (stream_->Read(&e)) {
      received_.fetch_add(1);
      dropped_.fetch_add(e.dropped_before());
      if (last != 0 && e.seq() != last + 1 + e.dropped_before()) unreported_.fetch_add(1);
      last = e.seq();
      if (slow_) std::this_thread::sleep_for(milliseconds(100));
    }
    const grpc::Status s = stream_->Finish();
    if (!stopping_.load()) {
      std::lock_guard<std::mutex> lock(mu_);
      ended_ = std::to_string(s.error_code()) + " " + s.error_message();
    }
  }

  const bool slow_;
  std::atomic<bool> stopping_{false};
  std::atomic<uint64_t> received_{0}, dropped_{0}, unreported_{0};
  std::mutex mu_;
  std::string ended_;
  grpc::ClientContext ctx_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Events::Stub> stub_;
  std::unique_ptr<grpc::ClientReader<v1::Event>> stream_;
  std::thread thread_;
};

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
    for (int id = 0; id < aibo::learning::kNumActions; ++id) {
      // A search ends only when the ball is found; the commands are ones that
      // end by themselves.
      if (id != static_cast<int>(aibo::learning::ActionId::kSearchPinkBall))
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
  void Lose(const std::string& why) {
    ++stats_.lost;
    if (stats_.lost_why.size() < 5) {
      stats_.lost_why.push_back("command " + std::to_string(pending_->seq) + " (" +
                                aibo::learning::ActionNameForId(pending_->action) +
                                "): " + why);
    }
    pending_.reset();
    cv_.notify_all();
  }

  void Write() {
    std::mt19937 rng(1);
    auto next = Clock::now();
    uint64_t seq = 0;
    while (!stopping_.load()) {
      v1::TeleopRequest r;
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (!stats_.ended.empty()) break;
        r.set_seq(++seq);
        if (pending_ && pending_->stage == Stage::kQueued &&
            Clock::now() - pending_->queued_at > queued_limit_) {
          Lose("queued " + std::to_string(queued_limit_.count()) +
               " ms ago and not run; " + std::to_string(pending_->passed_by) +
               " other commands were acknowledged since");
        }
        const bool idle = commands_on_ && !Outstanding() && Clock::now() >= next_command_;
        if (idle && judge_due_) {
          judge_due_ = false;
          judging_ = seq;
          ++stats_.judgements;
          if (++judgement_count_ % 2 == 1) {
            r.mutable_praise();
          } else {
            r.mutable_scold();
          }
        } else if (idle) {
          const int action = actions_[rng() % actions_.size()];
          r.set_command(action);
          pending_ = Pending{seq, action, Stage::kSent, {}, 0};
          ++stats_.sent;
        } else {
          r.mutable_heartbeat();
        }
        ++stats_.messages;
      }
      if (!stream_->Write(r)) break;
      next += period_;
      const auto now = Clock::now();
      if (now > next + period_) {
        std::lock_guard<std::mutex> lock(mu_);
        ++stats_.late_ticks;
        next = now;  // keep the rate from here; no burst to catch up
      }
      std::this_thread::sleep_until(next);
    }
  }

  void Read() {
    v1::TeleopUpdate u;
    while (stream_->Read(&u)) {
      std::lock_guard<std::mutex> lock(mu_);
      OnUpdate(u);
      cv_.notify_all();
    }
    const grpc::Status s = stream_->Finish();
    std::lock_guard<std::mutex> lock(mu_);
    if (!stopping_.load()) {
      stats_.ended = std::to_string(s.error_code()) + " " + s.error_message();
      if (pending_ && pending_->stage != Stage::kSent) Lose("the stream ended");
      pending_.reset();
    }
    judging_ = 0;
    cv_.notify_all();
  }

  // REQUIRES: mu_ held.
  void OnUpdate(const v1::TeleopUpdate& u) {
    std::mt19937& rng = gap_rng_;
    if (u.has_accepted()) {
      accepted_ = true;
    } else if (u.has_queued()) {
      if (pending_ && u.seq() == pending_->seq && pending_->stage == Stage::kSent) {
        pending_->stage = Stage::kQueued;
        pending_->queued_at = Clock::now();
        ++stats_.queued;
      }
    } else if (u.has_action()) {
      const bool ours = u.action().source() == v1::ACTION_SOURCE_PERSON && pending_ &&
                        u.seq() == pending_->seq && pending_->stage != Stage::kRunning;
      if (ours) {
        pending_->stage = Stage::kRunning;
        ++stats_.acknowledged;
        return;
      }
      if (u.action().source() == v1::ACTION_SOURCE_POLICY) ++stats_.policy_actions;
      if (pending_ && pending_->stage == Stage::kRunning) {
        Lose("command " + std::to_string(u.action().command_id()) + " (" +
             u.action().action().name() + ") was sent before it finished");
      } else if (pending_ && pending_->stage == Stage::kQueued) {
        // Queued is answered at once, the ActionTaken of the actions ahead only
        // once their records commit: these may still be those.
        ++pending_->passed_by;
      }
    } else if (u.has_step()) {
      if (pending_ && pending_->stage == Stage::kRunning) {
        if (u.step().action().id() == pending_->action) {
          ++stats_.executed;
          pending_.reset();
          if (stats_.executed % 10 == 0) judge_due_ = true;
          next_command_ = Clock::now() + milliseconds(rng() % 500);
        } else {
          Lose("the step after it was " + u.step().action().name());
        }
      }
    } else if (u.has_rejected()) {
      if (pending_ && u.seq() == pending_->seq) {
        if (pending_->stage == Stage::kRunning) {
          Lose("acknowledged, then refused: " + u.rejected().message());
        } else {
          ++stats_.refused;  // said at once, or when its queued turn came: not lost
          ++stats_.refusals[u.rejected().message().substr(0, 64)];
          pending_.reset();
        }
      } else if (u.seq() == judging_) {
        judging_ = 0;
      }
    } else if (u.has_feedback()) {
      if (u.seq() == judging_) {
        judging_ = 0;
        ++stats_.judged;
      }
    }
  }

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

// VmRSS and open descriptors of the processes, from /proc every few seconds
// and at the moments the soak marks.
class Sampler {
 public:
  struct Sample {
    double t_s;
    std::string mark;  // "" for a periodic sample
    std::vector<long> rss_kib;
    std::vector<int> fds;
  };
  Sampler(std::vector<pid_t> pids, double every_s)
      : pids_(std::move(pids)),
        every_(std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(every_s))),
        t0_(Clock::now()),
        thread_([this] { Run(); }) {}
  ~Sampler() { Stop(); }

  void Stop() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stopping_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  // Takes a sample now, marked; returns its index.
  size_t Mark(const std::string& mark) {
    std::lock_guard<std::mutex> lock(mu_);
    samples_.push_back(Take(mark));
    return samples_.size() - 1;
  }
  std::vector<Sample> samples() {
    std::lock_guard<std::mutex> lock(mu_);
    return samples_;
  }

 private:
  Sample Take(const std::string& mark) const {
    Sample s{std::chrono::duration<double>(Clock::now() - t0_).count(), mark, {}, {}};
    for (pid_t p : pids_) {
      s.rss_kib.push_back(aibo::testing::VmRssKib(p));
      s.fds.push_back(aibo::testing::OpenFds(p));
    }
    return s;
  }
  void Run() {
    std::unique_lock<std::mutex> lock(mu_);
    while (!stopping_) {
      samples_.push_back(Take(""));
      cv_.wait_for(lock, every_, [&] { return stopping_; });
    }
  }

  const std::vector<pid_t> pids_;
  const Clock::duration every_;
  const Clock::time_point t0_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::vector<Sample> samples_;
  std::thread thread_;
};

// The address a line "... listening on HOST:PORT" in `path` names, once
// `owner` has written it; "" when it exits first or 20 s pass.
std::string WaitForListening(const std::string& path, aibo::ChildProcess* owner) {
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (owner != nullptr && Clock::now() < deadline && owner->Running()) {
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
      const size_t at = line.find("listening on ");
      if (at != std::string::npos) return line.substr(at + 13);
    }
    std::this_thread::sleep_for(milliseconds(20));
  }
  return "";
}

aibo::ChildOptions Logged(const std::string& dir, const std::string& name,
                          std::vector<std::string> args) {
  aibo::ChildOptions o;
  o.args = std::move(args);
  o.stdout_to = aibo::ChildOptions::Stdout::kFile;
  o.stdout_path = dir + "/" + name + ".out";
  o.stderr_path = dir + "/" + name + ".err";
  return o;
}

std::unique_ptr<aibo::ChildProcess> Start(const std::string& bin, aibo::ChildOptions o) {
  aibo::StatusOr<std::unique_ptr<aibo::ChildProcess>> c =
      aibo::ChildProcess::Start(bin, std::move(o));
  if (!c.ok()) {
    std::fprintf(stderr, "soak: %s\n", c.status().ToString().c_str());
    return nullptr;
  }
  return std::move(*c);
}

grpc::Status SetMode(v1::Control::Stub* control, const std::string& mode) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::SetModeRequest req;
  req.set_mode(mode);
  v1::ModeReply reply;
  return control->SetMode(&ctx, req, &reply);
}

// One dream through Control, as `aiboctl dream start` runs it; its last
// progress message, or the call's error.
std::string Dream(v1::Control::Stub* control, bool* installed) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  v1::StartDreamingRequest req;
  req.set_threads(1);  // the machine is shared; one core for the dream
  auto reader = control->StartDreaming(&ctx, req);
  v1::DreamProgress p;
  v1::DreamProgress last;
  while (reader->Read(&p)) last = p;
  const grpc::Status s = reader->Finish();
  *installed = s.ok() && last.done() && last.installed();
  if (!s.ok()) return "refused: " + s.error_message();
  return last.phase() + ", " + std::to_string(last.episodes()) + " episodes, " +
         std::to_string(last.transitions()) + " transitions" +
         (last.message().empty() ? "" : ": " + last.message());
}

// What the learner holds, for reading memory growth against.
v1::StatusReply LearnerStatus(v1::Control::Stub* control) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::StatusReply reply;
  (void)control->GetStatus(&ctx, v1::GetStatusRequest(), &reply);
  return reply;
}

// deploy/aibod.toml with its learner's memory_length set to `m` (a small
// state space fills its table early, so later growth is not the learning's),
// written to `path`; false (having said why) when it cannot be.
bool WriteConfig(const std::string& path, int m) {
  std::ifstream in(AIBOD_CONFIG);
  std::ostringstream out;
  bool set = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("memory_length", 0) == 0) {
      line = "memory_length = " + std::to_string(m);
      set = true;
    }
    out << line << '\n';
  }
  if (!set) {
    std::fprintf(stderr, "soak: %s has no memory_length line to set\n", AIBOD_CONFIG);
    return false;
  }
  std::ofstream(path) << out.str();
  return true;
}

double Mib(long kib) { return static_cast<double>(kib) / 1024.0; }

// Set by SIGINT or SIGTERM: the soak ends early and reports what it has.
std::atomic<bool> g_interrupted{false};
void OnSignal(int) { g_interrupted.store(true); }

// The children's pids, for the terminate handler: the ChildProcess
// destructors stop them on every other way out.
std::vector<pid_t> g_children;
void KillChildren() {
  for (pid_t p : g_children) kill(p, SIGKILL);
  std::abort();
}

}  // namespace

int main(int argc, char** argv) {
  const std::optional<Options> parsed = ParseArgs(argc, argv);
  if (!parsed) return 2;
  const Options& o = *parsed;
  struct sigaction sa = {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::set_terminate(KillChildren);
  char tmpl[] = "/tmp/aibo-soak-XXXXXX";
  if (mkdtemp(tmpl) == nullptr) {
    std::perror("mkdtemp");
    return 2;
  }
  const std::string dir = tmpl;
  const std::string load_before = LoadAverage();

  std::unique_ptr<aibo::ChildProcess> sim = Start(
      AIBO_SIM_BIN,
      Logged(dir, "aibo-sim", {"--port", "0", "--speed", o.sim_speed, "--seed", "1"}));
  if (sim) g_children.push_back(sim->pid());
  const std::string robot = WaitForListening(dir + "/aibo-sim.out", sim.get());
  std::string config = AIBOD_CONFIG;
  if (o.memory_length >= 0) {
    config = dir + "/aibod.toml";
    if (!WriteConfig(config, o.memory_length)) return 2;
  }
  std::unique_ptr<aibo::ChildProcess> aibod = Start(
      AIBOD_BIN,
      Logged(dir, "aibod",
             {"--config", config, "--log-level", "warn", "--state-dir", dir + "/state",
              "--listen", "127.0.0.1:0", "--port-file", dir + "/port", "--metrics-listen",
              "off", "--lease-timeout-ms", std::to_string(o.lease_ms),
              "--action-timeout-ms", std::to_string(o.action_timeout_ms)}));
  if (aibod) g_children.push_back(aibod->pid());
  const int port =
      aibo::bench::WaitForPortFile(dir + "/port", aibod.get(), std::chrono::seconds(30));
  if (robot.empty() || port <= 0) {
    std::fprintf(stderr, "soak: %s did not start (logs in %s)\n",
                 robot.empty() ? "aibo-sim" : "aibod", dir.c_str());
    return 2;
  }
  const std::string address = "127.0.0.1:" + std::to_string(port);
  std::unique_ptr<aibo::ChildProcess> bridge =
      Start(RCODE_BRIDGE_BIN,
            Logged(dir, "rcode-bridge",
                   {"--robot", robot, "--aibod", address, "--actions", ACTIONS_FILE,
                    "--frame-rate", std::to_string(o.frame_rate)}));
  if (bridge == nullptr) return 2;
  g_children.push_back(bridge->pid());
  std::vector<aibo::ChildProcess*> procs = {aibod.get(), bridge.get(), sim.get()};
  const std::vector<std::string> names = {"aibod", "rcode-bridge", "aibo-sim"};
  auto all_running = [&] {
    for (aibo::ChildProcess* p : procs)
      if (!p->Running()) return false;
    return true;
  };

  auto control = v1::Control::NewStub(OwnChannel(address));
  grpc::Status online;
  for (auto until = Clock::now() + std::chrono::seconds(30); Clock::now() < until;) {
    online = SetMode(control.get(), "combined");
    if (online.ok()) break;
    std::this_thread::sleep_for(milliseconds(100));
  }
  if (!online.ok()) {
    std::fprintf(stderr, "soak: combined mode refused: %s (logs in %s)\n",
                 online.error_message().c_str(), dir.c_str());
    return 2;
  }

  std::printf(
      "soak: %.1f min after a %.0f s idle phase; %d Events subscribers (every %dth "
      "slow), teleop %.0f Hz, rcode-bridge --frame-rate %d, aibo-sim --speed %s, a "
      "dream every %.0f s; load average before: %s\n",
      o.minutes, o.idle_s, o.subscribers, o.slow_every, o.teleop_hz, o.frame_rate,
      o.sim_speed.c_str(), o.active_s, load_before.c_str());
  std::fflush(stdout);

  Sampler sampler({aibod->pid(), bridge->pid(), sim->pid()}, o.sample_s);
  LatencyProbe probe(OwnChannel(address));
  Teleop teleop(OwnChannel(address), o.teleop_hz,
                milliseconds(o.action_timeout_ms + 5000));
  bool failed_early = !teleop.WaitAccepted(std::chrono::seconds(10));
  if (failed_early) std::fprintf(stderr, "soak: the teleop lease was not granted\n");

  // Sleeps `s` seconds; false when a process died or a signal came first.
  auto hold = [&](double s) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(s));
    while (Clock::now() < until && all_running() && !g_interrupted.load())
      std::this_thread::sleep_for(milliseconds(200));
    return all_running() && !g_interrupted.load();
  };

  // The idle phase.
  const size_t idle_mark = sampler.Mark("idle");
  probe.SetPhase(0);
  teleop.Resume();
  if (!failed_early) failed_early = !hold(o.idle_s);
  probe.SetPhase(-1);

  // The soak.
  std::vector<std::unique_ptr<Subscriber>> subscribers;
  for (int i = 0; i < o.subscribers && !failed_early; ++i) {
    subscribers.push_back(std::make_unique<Subscriber>(
        address, o.slow_every > 0 && i % o.slow_every == o.slow_every - 1));
  }
  size_t start_mark = sampler.Mark("soak begins");
  const auto soak_end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(o.minutes * 60));
  const double active_s = std::min(o.active_s, std::max(1.0, o.minutes * 30));
  int dreams = 0, dreams_installed = 0;
  v1::StatusReply learner_start = LearnerStatus(control.get());
  std::vector<std::string> dream_problems;
  std::string mode_problem;
  auto last_progress = Clock::now();
  while (!failed_early && !g_interrupted.load() && Clock::now() < soak_end) {
    probe.SetPhase(1);
    teleop.Resume();
    const double left = std::chrono::duration<double>(soak_end - Clock::now()).count();
    if (!hold(std::min(active_s, std::max(0.0, left)))) break;
    if (!o.dreams) continue;
    probe.SetPhase(-1);
    teleop.Settle(std::chrono::seconds(30));
    grpc::Status s = SetMode(control.get(), "offline");
    if (s.ok()) {
      bool installed = false;
      const std::string what = Dream(control.get(), &installed);
      ++dreams;
      if (installed) {
        if (++dreams_installed == 1) {
          start_mark = sampler.Mark("after the first dream");
          learner_start = LearnerStatus(control.get());
        }
      } else if (dream_problems.size() < 3) {
        dream_problems.push_back(what);
      }
      s = SetMode(control.get(), "combined");
    }
    if (!s.ok()) {
      mode_problem = s.error_message();
      break;
    }
    if (Clock::now() - last_progress >= std::chrono::seconds(60)) {
      last_progress = Clock::now();
      const size_t mark = sampler.Mark("progress");
      const Sampler::Sample now = sampler.samples()[mark];
      const Teleop::Stats t = teleop.stats();
      std::printf(
          "%5.0f s: VmRSS aibod %.1f, rcode-bridge %.1f, aibo-sim %.1f MiB; "
          "%llu commands executed, %llu lost; %d dreams; load %s\n",
          now.t_s, Mib(now.rss_kib[0]), Mib(now.rss_kib[1]), Mib(now.rss_kib[2]),
          (unsigned long long)t.executed, (unsigned long long)t.lost, dreams,
          LoadAverage().c_str());
      std::fflush(stdout);
    }
  }
  probe.SetPhase(-1);
  teleop.Settle(std::chrono::seconds(30));
  const size_t end_mark = sampler.Mark("soak ends");
  const v1::StatusReply learner_end = LearnerStatus(control.get());
  const bool alive = all_running();
  std::vector<Subscriber::Figures> figures;
  for (auto& sub : subscribers) {
    sub->Stop();
    figures.push_back(sub->figures());
  }
  subscribers.clear();  // their connections close too, as closed tabs' do
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const size_t after_mark = sampler.Mark("3 s after the subscribers left");
  probe.Stop();
  teleop.Stop();
  sampler.Stop();
  const std::string load_after = LoadAverage();
  std::vector<int> exit_codes;
  for (aibo::ChildProcess* p : {bridge.get(), aibod.get(), sim.get()})
    exit_codes.push_back(p->Stop(std::chrono::seconds(10)));

  // The figures.
  const std::vector<Sampler::Sample> samples = sampler.samples();
  bool ok = !failed_early && alive && mode_problem.empty();
  std::printf("load average after: %s\n\n", load_after.c_str());
  std::printf("memory (VmRSS, MiB) and open descriptors, %zu samples every %.0f s\n",
              samples.size(), o.sample_s);
  std::printf("%-13s %8s %8s %8s %8s %8s %7s | %5s %5s %5s %5s %5s\n", "process", "idle",
              "start", "peak", "end", "after", "growth", "idle", "start", "peak", "end",
              "after");
  for (size_t p = 0; p < names.size(); ++p) {
    long peak = 0;
    int peak_fds = 0;
    for (size_t i = start_mark; i <= end_mark && i < samples.size(); ++i) {
      peak = std::max(peak, samples[i].rss_kib[p]);
      peak_fds = std::max(peak_fds, samples[i].fds[p]);
    }
    const long start = samples[start_mark].rss_kib[p], end = samples[end_mark].rss_kib[p];
    const double growth = start > 0 ? 100.0 * (end - start) / start : 0;
    const bool grew = o.timing_targets && growth >= 5.0;
    if (grew) ok = false;
    std::printf("%-13s %8.1f %8.1f %8.1f %8.1f %8.1f %6.1f%%%s | %5d %5d %5d %5d %5d\n",
                names[p].c_str(), Mib(samples[idle_mark].rss_kib[p]), Mib(start),
                Mib(peak), Mib(end), Mib(samples[after_mark].rss_kib[p]), growth,
                grew ? "!" : "", samples[idle_mark].fds[p], samples[start_mark].fds[p],
                peak_fds, samples[end_mark].fds[p], samples[after_mark].fds[p]);
  }
  std::printf("(start: %s at %.0f s; end at %.0f s; growth = end / start - 1)\n",
              samples[start_mark].mark.c_str(), samples[start_mark].t_s,
              samples[end_mark].t_s);
  std::printf(
      "learner from start to end: %llu -> %llu states in the table, %llu -> "
      "%llu steps, episode %llu -> %llu\n",
      (unsigned long long)learner_start.table_states(),
      (unsigned long long)learner_end.table_states(),
      (unsigned long long)learner_start.steps_total(),
      (unsigned long long)learner_end.steps_total(),
      (unsigned long long)learner_start.episode(),
      (unsigned long long)learner_end.episode());

  const LatencyProbe::Samples idle = probe.Take(0), soak = probe.Take(1);
  std::printf(
      "\nframe -> command (ms): aibod's frame event to its ActionChosen "
      "(in aibod) and to that event reaching a subscriber (delivered)\n");
  for (const auto& [label, s] :
       {std::pair<const char*, const LatencyProbe::Samples&>{"idle", idle},
        std::pair<const char*, const LatencyProbe::Samples&>{"soak", soak}}) {
    std::printf(
        "%-5s %6zu samples  in aibod p50 %.3f p99 %.3f max %.3f  |  delivered "
        "p50 %.3f p99 %.3f max %.3f\n",
        label, s.delivered_ms.size(), Percentile(s.in_aibod_ms, 0.5),
        Percentile(s.in_aibod_ms, 0.99), Percentile(s.in_aibod_ms, 1.0),
        Percentile(s.delivered_ms, 0.5), Percentile(s.delivered_ms, 0.99),
        Percentile(s.delivered_ms, 1.0));
  }
  // The target is aibod's own frame -> command (its step_latency histogram's
  // span); delivered adds this process's 51 reader threads on the same cores.
  const double p99_idle = Percentile(idle.in_aibod_ms, 0.99);
  const double p99_soak = Percentile(soak.in_aibod_ms, 0.99);
  const double ratio = p99_idle > 0 ? p99_soak / p99_idle : 0;
  const double delivered_ratio = Percentile(soak.delivered_ms, 0.99) /
                                 std::max(1e-9, Percentile(idle.delivered_ms, 0.99));
  std::printf("p99 soak / idle: in aibod %.2fx, delivered %.2fx\n", ratio,
              delivered_ratio);
  if (o.timing_targets &&
      (idle.in_aibod_ms.empty() || soak.in_aibod_ms.empty() || ratio > 2.0)) {
    ok = false;
  }

  const Teleop::Stats t = teleop.stats();
  std::printf(
      "\nteleop: %llu messages (%llu ticks late), %llu commands sent: %llu queued, %llu "
      "acknowledged, %llu executed, %llu refused, %llu lost; %llu judgements, %llu "
      "answered; %llu policy actions between\n",
      (unsigned long long)t.messages, (unsigned long long)t.late_ticks,
      (unsigned long long)t.sent, (unsigned long long)t.queued,
      (unsigned long long)t.acknowledged, (unsigned long long)t.executed,
      (unsigned long long)t.refused, (unsigned long long)t.lost,
      (unsigned long long)t.judgements, (unsigned long long)t.judged,
      (unsigned long long)t.policy_actions);
  for (const std::string& why : t.lost_why) std::printf("  lost %s\n", why.c_str());
  for (const auto& [why, n] : t.refusals)
    std::printf("  refused x%d: %s\n", n, why.c_str());
  if (!t.ended.empty()) std::printf("  the teleop stream ended: %s\n", t.ended.c_str());
  if (t.lost > 0 || t.executed == 0 || !t.ended.empty()) ok = false;

  std::printf("dreams: %d, %d installed\n", dreams, dreams_installed);
  for (const std::string& p : dream_problems)
    std::printf("  not installed: %s\n", p.c_str());
  if (!mode_problem.empty())
    std::printf("  mode change refused: %s\n", mode_problem.c_str());
  if (o.dreams && dreams_installed == 0) ok = false;
  for (const auto& [what, f] : probe.Faults())
    std::printf("aibod fault %s x%d, first: %s\n", what.c_str(), f.first,
                f.second.c_str());

  uint64_t unreported = 0;
  std::printf("\nevents per subscriber (received/dropped; s = slow reader):\n");
  for (size_t i = 0; i < figures.size(); ++i) {
    const Subscriber::Figures& f = figures[i];
    unreported += f.unreported;
    std::printf("%2zu%s %7llu/%-6llu%s", i, f.slow ? "s" : " ",
                (unsigned long long)f.received, (unsigned long long)f.dropped,
                i % 5 == 4 ? "\n" : "  ");
  }
  if (figures.size() % 5 != 0) std::printf("\n");
  for (size_t i = 0; i < figures.size(); ++i) {
    if (!figures[i].ended.empty())
      std::printf("subscriber %zu ended early: %s\n", i, figures[i].ended.c_str());
  }
  std::printf("sequence gaps not reported as dropped: %llu\n",
              (unsigned long long)unreported);
  if (unreported > 0) ok = false;

  for (size_t i = 0; i < exit_codes.size(); ++i) {
    if (exit_codes[i] != 0) {
      std::printf("%s exited %d\n",
                  (i == 0   ? "rcode-bridge"
                   : i == 1 ? "aibod"
                            : "aibo-sim"),
                  exit_codes[i]);
      ok = false;
    }
  }
  if (!alive) std::printf("a process died during the soak (logs in %s)\n", dir.c_str());
  if (g_interrupted.load()) {
    std::printf("interrupted: the figures cover the soak up to the signal\n");
    ok = false;
  }
  std::printf("\n%s: commands lost %llu (target 0)", ok ? "PASS" : "FAIL",
              (unsigned long long)t.lost);
  if (o.timing_targets)
    std::printf(", RSS growth < 5%%, p99 in aibod %.2fx idle (target <= 2x)", ratio);
  std::printf("\n");
  if (o.keep || !ok) {
    std::printf("logs and store kept in %s\n", dir.c_str());
  } else {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  return ok ? 0 : 1;
}
