#include "tests/integration/daemon_harness.h"

#include <arpa/inet.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/impl/codegen/client_unary_call.h>
#include <grpcpp/impl/codegen/rpc_method.h>
#include <grpcpp/impl/codegen/sync_stream.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace aibo::testing {
namespace {

// Distance edges are the thesis's 4-slot table; Pink_Ball is 0/1.
constexpr char kConfig[] = R"(
log_level = "warn"
lease_timeout_ms = 500
action_timeout_ms = 4000
praise_voice_ids = [1]
scold_voice_ids = [2]

[learner]
profile = "custom"
memory_length = 1
alpha = 0.3
beta = 9
r_rc = 0.2
actions = ["do_nothing", "sit_down", "walk_forward", "turn_left", "search_pink_ball"]

[[learner.sensors]]
name = "Pink_Ball"
kind = "integer"
min = 0
max = 1

[[learner.sensors]]
name = "Distance"
kind = "edges"
min = 100
max = 900
edges = [300, 500, 700]
)";

// Starts aibod with `args`; null (and a test failure) when it cannot.
std::unique_ptr<ChildProcess> Spawn(const std::vector<std::string>& args) {
  ChildOptions o;
  o.args = args;
  StatusOr<std::unique_ptr<ChildProcess>> c =
      ChildProcess::Start(AIBOD_BIN, std::move(o));
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return c.ok() ? std::move(*c) : nullptr;
}

}  // namespace

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TempDir::TempDir(const std::string& prefix) {
  std::string tmpl = "/tmp/" + prefix + "-XXXXXX";
  if (mkdtemp(tmpl.data()) != nullptr) path_ = tmpl;
  EXPECT_FALSE(path_.empty()) << "cannot make " << tmpl;
}

TempDir::~TempDir() {
  std::error_code ec;
  if (!path_.empty()) std::filesystem::remove_all(path_, ec);
}

Daemon::Daemon(DaemonOptions options) {
  config_ = dir_.Path("aibod.toml");
  const std::string& config = config_;
  local_socket_ =
      "unix:" + (options.state_dir.empty() ? dir_.Path("state") : options.state_dir) +
      "/aibod.sock";
  std::ofstream(config) << options.root_toml << "\n" << kConfig << options.extra_toml;
  std::vector<std::string> args = {
      "--config",
      config,
      "--listen",
      options.listen,
      "--port-file",
      dir_.Path("port"),
      "--metrics-listen",
      "127.0.0.1:0",
      "--metrics-port-file",
      dir_.Path("metrics_port"),
      "--state-dir",
      options.state_dir.empty() ? dir_.Path("state") : options.state_dir};
  args.insert(args.end(), options.extra_args.begin(), options.extra_args.end());
  child_ = Spawn(args);
  if (!child_) return;
  const auto read_metrics_port = [this] {
    if (std::filesystem::exists(dir_.Path("metrics_port")))
      metrics_port_ = std::atoi(ReadText(dir_.Path("metrics_port")).c_str());
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    if (std::filesystem::exists(dir_.Path("port"))) {
      port_ = std::atoi(ReadText(dir_.Path("port")).c_str());
      read_metrics_port();
      break;
    }
    if (!running()) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (port_ <= 0) return;
  grpc::ChannelArguments args_for_channel;
  if (!options.tls_target.empty())
    args_for_channel.SetSslTargetNameOverride(options.tls_target);
  channel_ = grpc::CreateCustomChannel(
      address(),
      options.credentials ? options.credentials : grpc::InsecureChannelCredentials(),
      args_for_channel);
  if (!options.wait_until_serving) return;
  // The port is bound before the store is recovered; aibod serves once health
  // says so.
  while (std::chrono::steady_clock::now() < deadline) {
    if (CheckHealth(channel_, nullptr, std::chrono::seconds(1)) == Health::kServing) {
      // A slow start writes the port file for its start-up server, before the
      // metrics server listens; aibod writes the metrics port before it serves.
      read_metrics_port();
      return;
    }
    if (!running()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  port_ = 0;  // never served: ok() is false
}

bool Daemon::running() {
  if (!child_) return false;
  if (child_->Running()) return true;
  child_.reset();
  return false;
}

Daemon::~Daemon() { Kill(); }

namespace {

// An empty grpc.health.v1.HealthCheckRequest (service "": the whole server).
grpc::ByteBuffer EmptyRequest() {
  grpc::Slice empty(std::string{});
  return grpc::ByteBuffer(&empty, 1);
}

// A HealthCheckResponse: field 1 (status), a varint; absent means UNKNOWN.
std::optional<Health> ParseHealth(const grpc::ByteBuffer& reply) {
  std::vector<grpc::Slice> slices;
  if (!reply.Dump(&slices).ok()) return std::nullopt;
  std::string bytes;
  for (const grpc::Slice& s : slices)
    bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  if (bytes.empty()) return Health::kUnknown;
  if (bytes.size() == 2 && bytes[0] == 0x08 && bytes[1] >= 0 && bytes[1] <= 3)
    return static_cast<Health>(bytes[1]);
  return std::nullopt;
}

}  // namespace

std::optional<Health> CheckHealth(const std::shared_ptr<grpc::Channel>& channel,
                                  grpc::Status* call, std::chrono::milliseconds timeout) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + timeout);
  const grpc::internal::RpcMethod method("/grpc.health.v1.Health/Check",
                                         grpc::internal::RpcMethod::NORMAL_RPC);
  grpc::ByteBuffer reply;
  grpc::Status s = grpc::internal::BlockingUnaryCall<grpc::ByteBuffer, grpc::ByteBuffer>(
      channel.get(), method, &ctx, EmptyRequest(), &reply);
  if (call != nullptr) *call = s;
  if (!s.ok()) return std::nullopt;
  return ParseHealth(reply);
}

HealthWatch::HealthWatch(const std::shared_ptr<grpc::Channel>& channel) {
  reader_ = std::thread([this, channel] {
    const grpc::internal::RpcMethod method("/grpc.health.v1.Health/Watch",
                                           grpc::internal::RpcMethod::SERVER_STREAMING);
    std::unique_ptr<grpc::ClientReader<grpc::ByteBuffer>> stream(
        grpc::internal::ClientReaderFactory<grpc::ByteBuffer>::Create(
            channel.get(), method, &ctx_, EmptyRequest()));
    grpc::ByteBuffer reply;
    while (stream->Read(&reply)) {
      if (std::optional<Health> h = ParseHealth(reply)) inbox.Push(*h);
    }
    ended.Push(stream->Finish());
  });
}

HealthWatch::~HealthWatch() {
  ctx_.TryCancel();
  reader_.join();
}

std::optional<Health> HealthWatch::WaitFor(Health want,
                                           std::chrono::milliseconds timeout) {
  return inbox.WaitFor([want](const Health& h) { return h == want; }, timeout);
}

int Daemon::Stop() {
  if (!child_) return -1000;
  child_->Signal(SIGTERM);
  const int code = child_->Wait();
  child_.reset();
  return code;
}

void Daemon::Signal(int sig) {
  if (child_) child_->Signal(sig);
}

void Daemon::Kill() {
  if (!child_) return;
  child_->Signal(SIGKILL);
  child_->Wait();
  child_.reset();
}

int Daemon::RunToExit(const std::vector<std::string>& args) {
  std::unique_ptr<ChildProcess> child = Spawn(args);
  return child ? child->Wait() : -1000;
}

std::string HttpGet(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return "";
  }
  const std::string req = "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  (void)!write(fd, req.data(), req.size());
  std::string out;
  char buf[4096];
  ssize_t n;
  while ((n = read(fd, buf, sizeof buf)) > 0) out.append(buf, static_cast<size_t>(n));
  close(fd);
  return out;
}

void SetToken(grpc::ClientContext* ctx, const std::string& token) {
  if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
}

grpc::Status SetModeOn(aibo::v1::Control::Stub* control, const std::string& mode,
                       const std::string& token, aibo::v1::ModeReply* reply) {
  grpc::ClientContext ctx;
  SetToken(&ctx, token);
  aibo::v1::SetModeRequest req;
  req.set_mode(mode);
  aibo::v1::ModeReply local;
  return control->SetMode(&ctx, req, reply != nullptr ? reply : &local);
}

aibo::v1::StatusReply StatusOf(aibo::v1::Control::Stub* control,
                               const std::string& token) {
  grpc::ClientContext ctx;
  SetToken(&ctx, token);
  aibo::v1::StatusReply reply;
  const grpc::Status s = control->GetStatus(&ctx, {}, &reply);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return reply;
}

// --- FakeRobot ---

void FakeRobot::Frame(int pink_ball, int distance, uint64_t seq) {
  aibo::v1::BridgeMessage m;
  auto* f = m.mutable_frame();
  f->set_seq(seq);
  auto* b = f->add_values();
  b->set_name("Pink_Ball");
  b->set_raw(pink_ball);
  auto* d = f->add_values();
  d->set_name("Distance");
  d->set_raw(distance);
  Send(m);
}

void FakeRobot::Finished(uint64_t command_id) {
  aibo::v1::BridgeMessage m;
  m.mutable_finished()->set_command_id(command_id);
  m.mutable_finished()->set_ok(true);
  Send(m);
}

std::optional<aibo::v1::RobotCommand> FakeRobot::NextAction() {
  return Next([](const aibo::v1::RobotCommand& c) { return c.has_action(); });
}

// --- FakeTeleop ---

void FakeTeleop::Send(uint64_t seq,
                      const std::function<void(aibo::v1::TeleopRequest*)>& fill) {
  aibo::v1::TeleopRequest r;
  r.set_seq(seq);
  fill(&r);
  FakeStream::Send(r);
}

void FakeTeleop::Command(int action_id, uint64_t seq) {
  Send(seq, [action_id](aibo::v1::TeleopRequest* r) { r->set_command(action_id); });
}
void FakeTeleop::Praise(uint64_t seq) {
  Send(seq, [](aibo::v1::TeleopRequest* r) { r->mutable_praise(); });
}
void FakeTeleop::Scold(uint64_t seq) {
  Send(seq, [](aibo::v1::TeleopRequest* r) { r->mutable_scold(); });
}
void FakeTeleop::Stop(uint64_t seq) {
  Send(seq, [](aibo::v1::TeleopRequest* r) { r->mutable_stop(); });
}
void FakeTeleop::Heartbeat() {
  Send(0, [](aibo::v1::TeleopRequest* r) { r->mutable_heartbeat(); });
}

// --- FakeDashboard ---

FakeDashboard::FakeDashboard(const std::shared_ptr<grpc::Channel>& channel,
                             bool skip_frames)
    : stub_(aibo::v1::Events::NewStub(channel)) {
  aibo::v1::SubscribeRequest req;
  req.set_skip_frames(skip_frames);
  stream_ = stub_->Subscribe(&ctx_, req);
  stream_->WaitForInitialMetadata();  // subscribed from here on
  reader_ = std::thread([this] {
    aibo::v1::Event e;
    while (stream_->Read(&e)) inbox.Push(e);
  });
}

FakeDashboard::~FakeDashboard() {
  ctx_.TryCancel();
  reader_.join();
  (void)stream_->Finish();
}

std::optional<aibo::v1::Event> FakeDashboard::Next(
    const std::function<bool(const aibo::v1::Event&)>& pred) {
  return inbox.WaitFor(pred);
}

void TeachSitDownAndJudge(FakeRobot& robot, FakeTeleop& teleop,
                          const std::function<bool()>& frame_taken, int first,
                          int distance, bool praise, uint64_t seq) {
  robot.Frame(0, 800, seq);
  ASSERT_TRUE(frame_taken());
  const int path[] = {first, kSitDown};
  const int distances[] = {600, distance};
  for (int i = 0; i < 2; ++i) {
    teleop.Command(path[i], seq + 1 + i);
    auto cmd = robot.NextAction();
    ASSERT_TRUE(cmd);
    ASSERT_EQ(cmd->action().action().id(), path[i]);
    robot.Finished(cmd->action().command_id());
    robot.Frame(1, distances[i], seq + 1 + i);
    ASSERT_TRUE(
        teleop.Next([](const aibo::v1::TeleopUpdate& u) { return u.has_step(); }));
  }
  if (praise) {
    teleop.Praise(seq + 3);
  } else {
    teleop.Scold(seq + 3);
  }
  auto fb = teleop.Next([](const aibo::v1::TeleopUpdate& u) {
    return u.has_feedback() || u.has_rejected();
  });
  ASSERT_TRUE(fb);
  ASSERT_TRUE(fb->has_feedback()) << fb->DebugString();
}

long MetricValue(const Daemon& daemon, const std::string& sample) {
  std::istringstream text(HttpGet(daemon.metrics_port(), "/metrics"));
  std::string line;
  while (std::getline(text, line)) {
    if (line.rfind(sample + " ", 0) == 0)
      return std::stol(line.substr(sample.size() + 1));
  }
  return -1;
}

bool WaitUntil(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return done();
}

DaemonOptions WithLimits(const std::string& limits) {
  DaemonOptions o;
  o.extra_toml = "\n[limits]\n" + limits;
  return o;
}

std::unique_ptr<ChildProcess> SpawnProgram(const std::string& bin,
                                           std::vector<std::string> args,
                                           bool pipe_stdout) {
  ChildOptions o;
  o.args = std::move(args);
  if (pipe_stdout) o.stdout_to = ChildOptions::Stdout::kPipe;
  StatusOr<std::unique_ptr<ChildProcess>> c = ChildProcess::Start(bin, std::move(o));
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return c.ok() ? std::move(*c) : nullptr;
}

}  // namespace aibo::testing
