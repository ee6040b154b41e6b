// aibod's listeners against the real binary: the TCP port and the Unix socket
// (server/detail/grpc_listener.h). A flood of connections that runs aibod out
// of file descriptors does not end gRPC or /metrics; a second aibod on the
// same port, socket or store stops naming it; both listeners serve at once,
// the socket trusted by its file permissions (a token optional there, a
// process of another uid refused and told why); the socket file's bad cases
// are start-up errors naming the file; and the lab set-up: robot and joystick
// on the socket, aiboctl over TLS from another address, all at once.
#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "clients/common/connection.h"
#include "clients/joy/teleop_session.h"
#include "tests/integration/daemon_harness.h"
#include "tests/integration/pki.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using std::chrono::milliseconds;
using std::chrono::seconds;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

// A GetStatus on a fresh channel (a new connection, as a new client makes).
grpc::Status StatusOn(const std::string& address, const std::string& token = "",
                      v1::StatusReply* reply = nullptr,
                      milliseconds timeout = milliseconds(2000)) {
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto control = v1::Control::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + timeout);
  SetToken(&ctx, token);
  v1::StatusReply ignored;
  return control->GetStatus(&ctx, v1::GetStatusRequest(), reply ? reply : &ignored);
}

bool StatusAnswers(const std::string& address) {
  return StatusOn(address, "", nullptr, milliseconds(500)).ok();
}

// Opens up to `n` TCP connections to 127.0.0.1:port that say nothing.
std::vector<int> OpenSilentConnections(int port, int n) {
  std::vector<int> fds;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  for (int i = 0; i < n; ++i) {
    const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) break;
    if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      close(fd);
      continue;
    }
    fds.push_back(fd);
  }
  return fds;
}

// Floods `port` with silent connections while aibod may hold only 128
// descriptors (as `prlimit --nofile=128`), holds them while aibod takes what
// it can, closes them, and returns the seconds until a new gRPC client is
// answered again (-1: not within 20 s).
double FloodAndTimeRecovery(Daemon& daemon, int port) {
  rlimit limit{128, 128};
  EXPECT_EQ(prlimit(daemon.pid(), RLIMIT_NOFILE, &limit, nullptr), 0);
  std::vector<int> flood = OpenSilentConnections(port, 400);
  EXPECT_GE(flood.size(), 200u);
  std::this_thread::sleep_for(seconds(2));
  for (int fd : flood) close(fd);
  const auto closed = Clock::now();
  if (!WaitUntil([&] { return StatusAnswers(daemon.address()); }, seconds(20))) return -1;
  return std::chrono::duration<double>(Clock::now() - closed).count();
}

// With the default descriptor_reserve the flood is shed before aibod runs
// out; with 0 it runs aibod into EMFILE itself (the case gRPC 1.51's own
// listener never recovers from). Either way gRPC answers again, on the port
// and on the socket.
TEST(DaemonListenersTest, GrpcServesAgainAfterAFloodRunsItOutOfDescriptors) {
  for (const std::string limits : {"", "descriptor_reserve = 0\n"}) {
    SCOPED_TRACE("[limits] " + limits);
    Daemon daemon(WithLimits(limits));
    ASSERT_TRUE(daemon.ok());
    const double resumed = FloodAndTimeRecovery(daemon, daemon.port());
    EXPECT_GE(resumed, 0) << "gRPC never answered again after the flood";
    EXPECT_TRUE(StatusAnswers(daemon.local_socket()));
    EXPECT_GE(MetricValue(daemon, "aibo_shed_connections_total{listener=\"grpc\"}"), 1);
    std::printf("gRPC flood ([limits] %s): answered %.3f s after it ended\n",
                limits.empty() ? "defaults" : limits.c_str(), resumed);
  }
}

TEST(DaemonListenersTest, MetricsServesAgainAfterAFloodRunsItOutOfDescriptors) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  const auto flooded = Clock::now();
  const double resumed = FloodAndTimeRecovery(daemon, daemon.metrics_port());
  EXPECT_GE(resumed, 0) << "gRPC never answered again after the /metrics flood";
  std::string page;
  EXPECT_TRUE(WaitUntil(
      [&] {
        page = HttpGet(daemon.metrics_port(), "/metrics");
        return page.find("200 OK") != std::string::npos;
      },
      seconds(20)))
      << "/metrics never answered again: " << page.substr(0, 200);
  EXPECT_GE(MetricValue(daemon, "aibo_shed_connections_total{listener=\"metrics\"}"), 1);
  std::printf("/metrics flood: answered %.3f s after the flood began\n",
              std::chrono::duration<double>(Clock::now() - flooded).count());
}

// Runs aibod with `args` (stderr to a file) and returns its exit code, or
// kills it and returns 99 when it still runs after 20 s; *err gets its stderr.
int RunBriefly(const std::vector<std::string>& args, const std::string& err_path,
               std::string* err) {
  ChildOptions o;
  o.args = args;
  o.stderr_path = err_path;
  StatusOr<std::unique_ptr<ChildProcess>> child =
      ChildProcess::Start(AIBOD_BIN, std::move(o));
  EXPECT_TRUE(child.ok()) << child.status().ToString();
  if (!child.ok()) return -1;
  const bool exited = WaitUntil([&] { return !(*child)->Running(); }, seconds(20));
  const int code = exited ? (*child)->Wait() : 99;
  if (!exited) (*child)->Stop(milliseconds(500));
  *err = ReadText(err_path);
  return code;
}

TEST(DaemonListenersTest, ASecondDaemonOnTheSamePortFailsNamingThePort) {
  Daemon first;
  ASSERT_TRUE(first.ok());
  TempDir dir("aibod-second");
  std::string err;
  const int code =
      RunBriefly({"--config", first.config_path(), "--listen", first.address(),
                  "--metrics-listen", "off", "--state-dir", dir.Path("state")},
                 dir.Path("err"), &err);
  EXPECT_EQ(code, 1) << err;
  EXPECT_THAT(err, HasSubstr("port " + std::to_string(first.port())));
  EXPECT_THAT(err, HasSubstr("in use"));
  // It stopped before it made anything.
  EXPECT_FALSE(std::filesystem::exists(dir.Path("state")));
  EXPECT_TRUE(StatusAnswers(first.address()));
}

TEST(DaemonListenersTest, ASecondDaemonOnTheSameStateDirFailsNamingIt) {
  Daemon first;
  ASSERT_TRUE(first.ok());
  TempDir dir("aibod-second");
  std::string err;
  const int code =
      RunBriefly({"--config", first.config_path(), "--listen", "127.0.0.1:0",
                  "--metrics-listen", "off", "--state-dir", first.state_dir() + "/state"},
                 dir.Path("err"), &err);
  EXPECT_NE(code, 0) << err;
  EXPECT_THAT(err, HasSubstr(first.state_dir() + "/state/aibod."));
  EXPECT_TRUE(StatusAnswers(first.address()));
  EXPECT_TRUE(StatusAnswers(first.local_socket()));
}

// A Control call and grpc.health.v1 on `address` (a fresh connection).
void ExpectServes(const std::string& address) {
  SCOPED_TRACE(address);
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  EXPECT_EQ(CheckHealth(channel), Health::kServing);
  EXPECT_TRUE(StatusOn(address).ok());
}

TEST(DaemonListenersTest, TheSocketAndTheTcpPortServeAtOnce) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  const std::string path = daemon.local_socket().substr(5);
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0) << path;
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);
  EXPECT_EQ(st.st_gid, getgid());
  ExpectServes(daemon.address());
  ExpectServes(daemon.local_socket());
  // A change made on one is seen on the other: one daemon behind both.
  auto local = v1::Control::NewStub(
      grpc::CreateChannel(daemon.local_socket(), grpc::InsecureChannelCredentials()));
  ASSERT_TRUE(SetModeOn(local.get(), "teach").ok());
  v1::StatusReply reply;
  ASSERT_TRUE(StatusOn(daemon.address(), "", &reply).ok());
  EXPECT_EQ(reply.mode(), "teach");
  EXPECT_EQ(daemon.Stop(), 0);
  EXPECT_FALSE(std::filesystem::exists(path)) << "the socket outlived a clean shutdown";
}

// A token file of an operator, a viewer and a robot, mode 0600.
std::string WriteTokens(const TempDir& dir) {
  const std::string path = dir.Path("tokens");
  std::ofstream(path) << "operator " << kPkiOperatorToken << "\nviewer "
                      << kPkiViewerToken << "\nrobot " << kPkiRobotToken << "\n";
  chmod(path.c_str(), 0600);
  return path;
}

// On the socket a call without a token has local_role; a token there still
// counts (and a bad one is refused); TCP keeps needing one.
TEST(DaemonListenersTest, OnTheSocketATokenIsOptional) {
  TempDir dir;
  DaemonOptions o;
  o.extra_args = {"--token-file", WriteTokens(dir)};
  Daemon daemon(o);
  ASSERT_TRUE(daemon.ok());
  auto local = v1::Control::NewStub(
      grpc::CreateChannel(daemon.local_socket(), grpc::InsecureChannelCredentials()));
  auto tcp = v1::Control::NewStub(daemon.channel());
  EXPECT_TRUE(SetModeOn(local.get(), "teach").ok());  // local_role operator
  EXPECT_EQ(SetModeOn(tcp.get(), "idle").error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(SetModeOn(local.get(), "idle", kPkiViewerToken).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(SetModeOn(local.get(), "idle", "not-a-token-0123456789").error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(SetModeOn(tcp.get(), "idle", kPkiOperatorToken).ok());

  DaemonOptions viewer = o;
  viewer.root_toml = "local_role = \"viewer\"\n";
  Daemon second(viewer);
  ASSERT_TRUE(second.ok());
  auto second_local = v1::Control::NewStub(
      grpc::CreateChannel(second.local_socket(), grpc::InsecureChannelCredentials()));
  const grpc::Status refused = SetModeOn(second_local.get(), "teach");
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_THAT(refused.error_message(), HasSubstr("local_role"));
  EXPECT_TRUE(StatusOn(second.local_socket()).ok());  // a viewer may read
  EXPECT_TRUE(SetModeOn(second_local.get(), "teach", kPkiOperatorToken).ok());
}

// A system user made for one test and removed after it (tests run as root).
class ThrowawayUser {
 public:
  ThrowawayUser() {
    name_ = "aibot" + std::to_string(getpid() % 100000) + "x" + std::to_string(next_++);
    std::string out;
    ok_ = RunShell("useradd --system --user-group --no-create-home --shell /bin/false " +
                       name_,
                   &out) == 0;
    error_ = out;
    const group* g = ok_ ? getgrnam(name_.c_str()) : nullptr;
    if (g != nullptr) gid_ = g->gr_gid;
  }
  ~ThrowawayUser() {
    if (ok_) (void)RunShell("userdel " + name_);
  }
  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  const std::string& name() const { return name_; }
  gid_t gid() const { return gid_; }
  // `command` run as this user; its exit code and output.
  int Run(const std::string& command, std::string* out) const {
    return RunShell("runuser -u " + name_ + " -- " + command, out);
  }

 private:
  static inline int next_ = 0;
  std::string name_, error_;
  bool ok_ = false;
  gid_t gid_ = 0;
};

#define REQUIRE_USER(user)                                                \
  if (geteuid() != 0) GTEST_SKIP() << "needs root to make a system user"; \
  ASSERT_TRUE((user).ok()) << (user).error()

// The socket's directory open to everyone, so only the socket's own mode
// decides.
void OpenUp(const Daemon& daemon) {
  chmod(daemon.state_dir().c_str(), 0755);
  chmod((daemon.state_dir() + "/state").c_str(), 0755);
}

TEST(DaemonListenersTest, AProcessOfAnotherUserCannotUseTheSocketAndIsToldWhy) {
  ThrowawayUser user;
  REQUIRE_USER(user);
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  OpenUp(daemon);
  const std::string ctl =
      std::string(AIBOCTL_BIN) + " --timeout 5 --addr " + daemon.local_socket();
  std::string out;
  EXPECT_NE(user.Run(ctl + " status", &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("permission denied on the socket " +
                             daemon.local_socket().substr(5)));
  const group* root_group = getgrgid(getgid());
  ASSERT_NE(root_group, nullptr);
  EXPECT_THAT(out,
              HasSubstr("add this user to group " + std::string(root_group->gr_name)))
      << out;
  EXPECT_EQ(RunShell(ctl + " status", &out), 0) << out;  // its owner may

  // Given the user's group, the socket lets the user in.
  DaemonOptions o;
  o.root_toml = "local_socket_group = \"" + user.name() + "\"\n";
  Daemon grouped(o);
  ASSERT_TRUE(grouped.ok());
  OpenUp(grouped);
  struct stat st {};
  ASSERT_EQ(stat(grouped.local_socket().substr(5).c_str(), &st), 0);
  EXPECT_EQ(st.st_gid, user.gid());
  EXPECT_EQ(user.Run(std::string(AIBOCTL_BIN) + " --timeout 5 --addr " +
                         grouped.local_socket() + " status",
                     &out),
            0)
      << out;
}

// A minimal config of aibod in `dir` ("state_dir" and more at the top).
std::string WriteConfig(const TempDir& dir, const std::string& top) {
  const std::string path = dir.Path("aibod.toml");
  std::ofstream(path) << "log_level = \"info\"\n" << top;
  return path;
}

TEST(DaemonListenersTest, BadSocketPathsAreStartUpErrorsNamingTheFile) {
  TempDir dir("aibod-sock");
  std::string err;
  const auto run = [&](const std::string& top,
                       const std::string& listen = "127.0.0.1:0") {
    return RunBriefly({"--config", WriteConfig(dir, top), "--listen", listen,
                       "--metrics-listen", "off"},
                      dir.Path("err"), &err);
  };
  const std::string state = "state_dir = \"" + dir.Path("state") + "\"\n";

  // A file that is not a socket: left as it was.
  std::ofstream(dir.Path("plain")) << "keep me\n";
  EXPECT_EQ(run(state + "local_socket = \"unix:" + dir.Path("plain") + "\"\n"), 2) << err;
  EXPECT_THAT(err, HasSubstr(dir.Path("plain")));
  EXPECT_THAT(err, HasSubstr("is not a socket"));
  EXPECT_EQ(ReadText(dir.Path("plain")), "keep me\n");
  EXPECT_FALSE(std::filesystem::exists(dir.Path("state")));

  // A directory that does not exist.
  EXPECT_EQ(run(state + "local_socket = \"unix:" + dir.Path("none/a.sock") + "\"\n"), 2)
      << err;
  EXPECT_THAT(err, HasSubstr(dir.Path("none")));
  EXPECT_THAT(err, HasSubstr("does not exist"));

  // An unknown group.
  EXPECT_EQ(run(state + "local_socket_group = \"no-such-group-aibo\"\n"), 2) << err;
  EXPECT_THAT(err, HasSubstr("no-such-group-aibo"));
  EXPECT_FALSE(std::filesystem::exists(dir.Path("state")));

  // A mode that is not octal; both listeners off.
  EXPECT_EQ(run(state + "local_socket_mode = \"rw-rw----\"\n"), 2) << err;
  EXPECT_THAT(err, HasSubstr("local_socket_mode"));
  EXPECT_EQ(run(state + "local_socket = \"\"\n", "off"), 2) << err;
  EXPECT_THAT(err, HasSubstr("both off"));

  // A live aibod on the socket.
  Daemon live;
  ASSERT_TRUE(live.ok());
  EXPECT_EQ(run(state + "local_socket = \"" + live.local_socket() + "\"\n"), 1) << err;
  EXPECT_THAT(err, HasSubstr(live.local_socket().substr(5)));
  EXPECT_THAT(err, HasSubstr("another process"));
  EXPECT_TRUE(StatusAnswers(live.local_socket()));
}

// A self-signed certificate whose validity ended a day ago, and its key,
// written as PEM (the openssl command line of Debian 12 cannot date one back).
bool WriteExpiredPair(const std::string& cert_path, const std::string& key_path) {
  EVP_PKEY* key = EVP_EC_gen("P-256");
  X509* cert = X509_new();
  bool ok = key != nullptr && cert != nullptr;
  if (ok) {
    X509_set_version(cert, 2);
    ASN1_INTEGER_set(X509_get_serialNumber(cert), 1);
    X509_gmtime_adj(X509_getm_notBefore(cert), -2 * 86400);
    X509_gmtime_adj(X509_getm_notAfter(cert), -86400);
    X509_NAME* name = X509_get_subject_name(cert);
    X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                               reinterpret_cast<const unsigned char*>("localhost"), -1,
                               -1, 0);
    X509_set_issuer_name(cert, name);
    X509_set_pubkey(cert, key);
    ok = X509_sign(cert, key, EVP_sha256()) > 0;
  }
  FILE* c = ok ? std::fopen(cert_path.c_str(), "w") : nullptr;
  FILE* k = ok ? std::fopen(key_path.c_str(), "w") : nullptr;
  ok = c != nullptr && k != nullptr && PEM_write_X509(c, cert) == 1 &&
       PEM_write_PrivateKey(k, key, nullptr, nullptr, 0, nullptr, nullptr) == 1;
  if (c != nullptr) std::fclose(c);
  if (k != nullptr) std::fclose(k);
  X509_free(cert);
  EVP_PKEY_free(key);
  return ok;
}

TEST(DaemonListenersTest, ACertificateThatDoesNotMatchItsKeyOrHasExpiredIsAStartUpError) {
  Pki pki;
  ASSERT_TRUE(pki.ok()) << pki.error();
  TempDir dir("aibod-cert");
  const std::string state = "state_dir = \"" + dir.Path("state") + "\"\n";
  std::string err;
  const auto run = [&](const std::string& cert, const std::string& key) {
    return RunBriefly({"--config",
                       WriteConfig(dir, state + "[security]\ntls_cert = \"" + cert +
                                            "\"\ntls_key = \"" + key + "\"\n"),
                       "--listen", "127.0.0.1:0", "--metrics-listen", "off"},
                      dir.Path("err"), &err);
  };
  // The client's key beside the server's certificate.
  EXPECT_EQ(run(pki.P("server.pem"), pki.P("client.key")), 2) << err;
  EXPECT_THAT(err, HasSubstr("security.tls_cert '" + pki.P("server.pem") +
                             "' does not match the key security.tls_key '" +
                             pki.P("client.key") + "'"));
  EXPECT_FALSE(std::filesystem::exists(dir.Path("state")));

  ASSERT_TRUE(WriteExpiredPair(dir.Path("old.pem"), dir.Path("old.key")));
  EXPECT_EQ(run(dir.Path("old.pem"), dir.Path("old.key")), 2) << err;
  EXPECT_THAT(err, HasSubstr("the certificate security.tls_cert '" + dir.Path("old.pem") +
                             "' has expired"));
  EXPECT_FALSE(std::filesystem::exists(dir.Path("state")));
}

TEST(DaemonListenersTest, ADirectoryWithoutWriteAccessIsAStartUpErrorNamingIt) {
  ThrowawayUser user;
  REQUIRE_USER(user);
  TempDir dir("aibod-sock");
  chmod(dir.path().c_str(), 0755);  // root's, readable: the user may not write it
  const std::string config = WriteConfig(
      dir, "state_dir = \"\"\nlocal_socket = \"unix:" + dir.Path("a.sock") + "\"\n");
  std::string out;
  const int code = user.Run(std::string(AIBOD_BIN) + " --config " + config +
                                " --listen 127.0.0.1:0 --metrics-listen off",
                            &out);
  EXPECT_EQ(code, 2) << out;
  EXPECT_THAT(out, HasSubstr(dir.path()));
  EXPECT_THAT(out, HasSubstr("not writable"));
  EXPECT_FALSE(std::filesystem::exists(dir.Path("a.sock")));
}

// A socket file left by a killed aibod is replaced; the socket alone serves.
TEST(DaemonListenersTest, AStaleSocketIsReplacedAndTheSocketAloneServes) {
  TempDir dir("aibod-sock");
  const std::string path = dir.Path("s.sock");
  {
    const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path.c_str());
    ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    close(fd);  // the file stays, nobody listens
  }
  ChildOptions o;
  o.args = {
      "--config",         WriteConfig(dir, "state_dir = \"" + dir.Path("state") + "\"\n"),
      "--listen",         "off",
      "--local-socket",   "unix:" + path,
      "--metrics-listen", "off"};
  o.stderr_path = dir.Path("err");
  StatusOr<std::unique_ptr<ChildProcess>> aibod =
      ChildProcess::Start(AIBOD_BIN, std::move(o));
  ASSERT_TRUE(aibod.ok()) << aibod.status().ToString();
  auto channel = grpc::CreateChannel("unix:" + path, grpc::InsecureChannelCredentials());
  EXPECT_TRUE(
      WaitUntil([&] { return CheckHealth(channel) == Health::kServing; }, seconds(20)))
      << ReadText(dir.Path("err"));
  EXPECT_TRUE(StatusAnswers("unix:" + path));
  EXPECT_THAT(ReadText(dir.Path("err")), HasSubstr("removed the stale socket"));
  (*aibod)->Signal(SIGTERM);
  EXPECT_EQ((*aibod)->Wait(), 0);
  EXPECT_FALSE(std::filesystem::exists(path));
}

// An IPv4 address of this host that is not loopback ("" when it has none).
std::string NonLoopbackAddress() {
  ifaddrs* all = nullptr;
  if (getifaddrs(&all) != 0) return "";
  std::string found;
  for (ifaddrs* a = all; a != nullptr && found.empty(); a = a->ifa_next) {
    if (a->ifa_addr == nullptr || a->ifa_addr->sa_family != AF_INET) continue;
    if ((a->ifa_flags & IFF_UP) == 0 || (a->ifa_flags & IFF_LOOPBACK) != 0) continue;
    char text[INET_ADDRSTRLEN];
    const auto* in = reinterpret_cast<const sockaddr_in*>(a->ifa_addr);
    if (inet_ntop(AF_INET, &in->sin_addr, text, sizeof text) != nullptr) found = text;
  }
  freeifaddrs(all);
  return found;
}

// The lab as it is meant to be set up, all at once: aibod with both listeners;
// on its socket rcode-bridge (with aibo-sim as the robot, a robot token) and
// aibo-joy's session (no token: local_role); aiboctl over TLS with an
// operator token at another address of this host, as from another machine,
// teaching through the joystick and then starting a dream remotely.
TEST(DaemonListenersTest,
     RobotAndJoystickOnTheSocketAndAiboctlOverTlsFromAnotherAddress) {
  const std::string ip = NonLoopbackAddress();
  if (ip.empty()) GTEST_SKIP() << "this host has no IPv4 address but loopback";
  Pki pki(ip);
  ASSERT_TRUE(pki.ok()) << pki.error();
  DaemonOptions o;
  o.listen = "0.0.0.0:0";
  o.extra_toml = pki.Toml(/*client_ca=*/false);
  o.extra_args = {"--token-file", pki.P("tokens")};
  o.credentials = pki.Credentials(/*client_cert=*/false);
  Daemon daemon(o);
  ASSERT_TRUE(daemon.ok());

  std::unique_ptr<ChildProcess> sim =
      SpawnProgram(AIBO_SIM_BIN,
                   {"--port", "0", "--control-listen", "127.0.0.1:0", "--speed", "max",
                    "--no-ball", "--noise", "0", "--seed", "1"},
                   true);
  ASSERT_NE(sim, nullptr);
  StatusOr<std::string> rcode = sim->ReadLine(seconds(20));
  ASSERT_TRUE(rcode.ok() && rcode->find("listening on") != std::string::npos);
  const std::string robot = rcode->substr(rcode->rfind(' ') + 1);
  std::unique_ptr<ChildProcess> bridge = SpawnProgram(
      RCODE_BRIDGE_BIN,
      {"--robot", robot, "--addr", daemon.local_socket(), "--token-file",
       pki.P("robot.token"), "--actions", AIBO_ACTIONS_TOML, "--frame-rate", "20"},
      false);
  ASSERT_NE(bridge, nullptr);
  v1::StatusReply st;
  EXPECT_TRUE(WaitUntil(
      [&] { return StatusOn(daemon.local_socket(), "", &st).ok() && st.robot_linked(); },
      seconds(60)))
      << "the bridge never linked over the socket";

  Inbox<std::string> lines;
  joy::TeleopSessionOptions jo;
  jo.aibod = clients::Connection(daemon.local_socket());
  jo.retry_interval = milliseconds(200);
  jo.print = [&](const std::string& line) {
    std::fprintf(stderr, "  aibo-joy| %s\n", line.c_str());
    lines.Push(line);
  };
  joy::TeleopSession joy(jo);
  joy.Start();
  std::atomic<bool> done{false};
  std::thread keep_alive([&] {
    while (!done) {
      joy.KeepAlive();
      std::this_thread::sleep_for(milliseconds(20));
    }
  });
  const auto joy_says = [&](const std::string& text) {
    return lines
        .WaitFor([&](const std::string& l) { return l.find(text) != std::string::npos; },
                 seconds(20))
        .has_value();
  };
  EXPECT_TRUE(joy_says("holding the teleop lease"));

  const std::string ctl = std::string(AIBOCTL_BIN) + " --timeout 20 --addr " + ip + ":" +
                          std::to_string(daemon.port()) + " --ca-file " +
                          pki.P("ca.pem") + " --token-file " + pki.P("op.token");
  std::string out;
  EXPECT_EQ(RunShell(ctl + " mode set teach", &out), 0) << out;
  // The person teaches with the joystick; the robot on the socket does it.
  joy::Intent sit;
  sit.kind = joy::IntentKind::kAction;
  sit.action = kSitDown;
  sit.source = "test";
  EXPECT_TRUE(WaitUntil([&] { return joy.Send(sit); }, seconds(10)));
  EXPECT_TRUE(WaitUntil(
      [&] {
        return StatusOn(daemon.local_socket(), "", &st).ok() && st.steps_total() >= 1;
      },
      seconds(60)))
      << "nothing was learnt from the joystick's command";
  done = true;
  keep_alive.join();
  joy.Close(/*stop=*/false);

  // From "another machine": offline, and a dream over what was taught.
  EXPECT_EQ(RunShell(ctl + " mode set offline", &out), 0) << out;
  EXPECT_EQ(RunShell(ctl + " dream start", &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("dream"));
  // Plain TCP off loopback is not let in.
  EXPECT_NE(RunShell(std::string(AIBOCTL_BIN) + " --timeout 5 --addr " + ip + ":" +
                         std::to_string(daemon.port()) + " status",
                     &out),
            0)
      << out;

  bridge->Signal(SIGTERM);
  EXPECT_EQ(bridge->Wait(), 0);
  sim->Signal(SIGTERM);
  EXPECT_EQ(sim->Wait(), 0);
  EXPECT_EQ(daemon.Stop(), 0);
}

}  // namespace
}  // namespace aibo::testing
