// aibod serving TLS with bearer tokens: a CA, a server certificate for
// 127.0.0.1/localhost and client certificates are made with the openssl
// command line (pki.h); gRPC clients and aiboctl connect with and without them.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <array>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "common/child_process.h"
#include "tests/integration/daemon_harness.h"
#include "tests/integration/pki.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using ::testing::HasSubstr;

grpc::Status GetStatus(const std::shared_ptr<grpc::Channel>& channel,
                       const std::string& token, v1::StatusReply* reply = nullptr) {
  auto stub = v1::Control::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  SetToken(&ctx, token);
  v1::StatusReply local;
  return stub->GetStatus(&ctx, {}, reply != nullptr ? reply : &local);
}

std::shared_ptr<grpc::Channel> Channel(const Daemon& d,
                                       std::shared_ptr<grpc::ChannelCredentials> creds) {
  return grpc::CreateChannel(d.address(), std::move(creds));
}

DaemonOptions TlsOptions(const Pki& pki, bool client_ca) {
  DaemonOptions o;
  o.extra_toml = pki.Toml(client_ca);
  o.extra_args = {"--token-file", pki.P("tokens")};
  o.credentials = pki.Credentials(/*client_cert=*/client_ca);
  return o;
}

TEST(DaemonTlsTest, ServesTlsWithTokens) {
  ASSERT_EQ(RunShell("openssl version"), 0) << "the openssl command line is needed";
  Pki pki;
  ASSERT_TRUE(pki.ok()) << pki.error();
  Daemon daemon(TlsOptions(pki, /*client_ca=*/false));
  ASSERT_TRUE(daemon.ok());

  // A client trusting the CA, with a valid token.
  v1::StatusReply st;
  grpc::Status s = GetStatus(daemon.channel(), "view-secret-0123456789", &st);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(st.mode(), "idle");
  EXPECT_EQ(CheckHealth(daemon.channel()), Health::kServing);

  // A wrong token, and none.
  s = GetStatus(daemon.channel(), "not-a-token");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED) << s.error_message();
  s = GetStatus(daemon.channel(), "");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED) << s.error_message();

  // Plaintext never reaches the services.
  s = GetStatus(Channel(daemon, grpc::InsecureChannelCredentials()),
                "view-secret-0123456789");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  // Nor does a client that trusts another CA.
  grpc::SslCredentialsOptions other;
  other.pem_root_certs = pki.Pem("other.pem");
  s = GetStatus(Channel(daemon, grpc::SslCredentials(other)), "view-secret-0123456789");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();

  // aiboctl --tls --ca-file, by address and by the certificate's DNS name.
  const std::string ctl = std::string(AIBOCTL_BIN) + " --tls --ca-file " +
                          pki.P("ca.pem") + " --token-file " + pki.P("op.token");
  std::string out;
  EXPECT_EQ(RunShell(ctl + " --addr " + daemon.address() + " status", &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("idle"));
  EXPECT_EQ(RunShell(ctl + " --addr localhost:" + std::to_string(daemon.port()) +
                         " mode set teach",
                     &out),
            0)
      << out;
  ASSERT_TRUE(GetStatus(daemon.channel(), "view-secret-0123456789", &st).ok());
  EXPECT_EQ(st.mode(), "teach");
  // Without --tls, and with the wrong CA, aiboctl fails and says so.
  EXPECT_NE(RunShell(std::string(AIBOCTL_BIN) + " --token-file " + pki.P("op.token") +
                         " --addr " + daemon.address() + " status",
                     &out),
            0)
      << out;
  EXPECT_NE(RunShell(std::string(AIBOCTL_BIN) + " --tls --ca-file " + pki.P("other.pem") +
                         " --token-file " + pki.P("op.token") + " --addr " +
                         daemon.address() + " status",
                     &out),
            0)
      << out;
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonTlsTest, AllInterfacesNeedTlsAndTokensAndThenServe) {
  Pki pki;
  ASSERT_TRUE(pki.ok()) << pki.error();
  DaemonOptions o = TlsOptions(pki, /*client_ca=*/false);
  o.listen = "0.0.0.0:0";
  Daemon daemon(o);
  ASSERT_TRUE(daemon.ok());
  grpc::Status s = GetStatus(daemon.channel(), "view-secret-0123456789");
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonTlsTest, ClientCertificatesAreRequiredWithAClientCa) {
  Pki pki;
  ASSERT_TRUE(pki.ok()) << pki.error();
  Daemon daemon(TlsOptions(pki, /*client_ca=*/true));
  ASSERT_TRUE(daemon.ok());

  // With the client certificate (the harness's channel).
  grpc::Status s = GetStatus(daemon.channel(), "view-secret-0123456789");
  EXPECT_TRUE(s.ok()) << s.error_message();
  s = GetStatus(daemon.channel(), "not-a-token");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED) << s.error_message();

  // Trusting the CA but presenting no certificate: the handshake is refused.
  s = GetStatus(Channel(daemon, pki.Credentials(/*client_cert=*/false)),
                "view-secret-0123456789");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  EXPECT_EQ(daemon.Stop(), 0);
}

// aiboctl over a TLS aibod that wants client certificates: one signed by
// tls_client_ca is let in; none, or one another CA signed, is refused, and the
// message names the fix; a certificate that is not its key's is refused by
// aiboctl itself before it connects (exit 2).
TEST(DaemonTlsTest, AiboctlPresentsItsClientCertificate) {
  Pki pki;
  ASSERT_TRUE(pki.ok()) << pki.error();
  Daemon daemon(TlsOptions(pki, /*client_ca=*/true));
  ASSERT_TRUE(daemon.ok());
  const std::string ctl = std::string(AIBOCTL_BIN) + " --timeout 5 --addr " +
                          daemon.address() + " --ca-file " + pki.P("ca.pem") +
                          " --token-file " + pki.P("op.token");
  const auto pair = [&pki](const std::string& cert, const std::string& key) {
    return " --cert " + pki.P(cert) + " --key " + pki.P(key);
  };
  std::string out;
  EXPECT_EQ(RunShell(ctl + pair("client.pem", "client.key") + " mode set teach", &out), 0)
      << out;
  v1::StatusReply st;
  ASSERT_TRUE(GetStatus(daemon.channel(), kPkiViewerToken, &st).ok());
  EXPECT_EQ(st.mode(), "teach");

  EXPECT_EQ(RunShell(ctl + " status", &out), 1) << out;
  EXPECT_THAT(out, HasSubstr("the server wants a client certificate: pass --cert/--key"));
  // A stream says so too.
  EXPECT_EQ(RunShell(ctl + " watch --count 1 --for 5", &out), 1) << out;
  EXPECT_THAT(out, HasSubstr("the server wants a client certificate: pass --cert/--key"));
  EXPECT_EQ(RunShell(ctl + pair("stranger.pem", "stranger.key") + " status", &out), 1)
      << out;
  EXPECT_THAT(out, HasSubstr("UNAVAILABLE"));
  EXPECT_THAT(out, HasSubstr("tls_client_ca did not sign the certificate --cert '" +
                             pki.P("stranger.pem") + "'"));

  EXPECT_EQ(RunShell(ctl + pair("client.pem", "server.key") + " status", &out), 2) << out;
  EXPECT_THAT(out, HasSubstr("does not match"));
  EXPECT_THAT(out, HasSubstr(pki.P("client.pem")));
  EXPECT_THAT(out, HasSubstr(pki.P("server.key")));
  EXPECT_EQ(RunShell(ctl + " --cert " + pki.P("client.pem") + " status", &out), 2) << out;
  EXPECT_THAT(out, HasSubstr("without --key"));
  EXPECT_EQ(daemon.Stop(), 0);
}

// rcode-bridge, which could speak only plaintext before, links to a TLS aibod
// that wants client certificates, with its own certificate and a robot token.
TEST(DaemonTlsTest, TheBridgeLinksOverMutualTls) {
  Pki pki;
  ASSERT_TRUE(pki.ok()) << pki.error();
  Daemon daemon(TlsOptions(pki, /*client_ca=*/true));
  ASSERT_TRUE(daemon.ok());
  ChildOptions o;
  o.args = {"--dry-run",         "--actions", AIBO_ACTIONS_TOML,   "--addr",
            daemon.address(),    "--ca-file", pki.P("ca.pem"),     "--cert",
            pki.P("client.pem"), "--key",     pki.P("client.key"), "--token-file",
            pki.P("robot.token")};
  o.stdout_to = ChildOptions::Stdout::kFile;
  o.stdout_path = pki.P("bridge.out");
  StatusOr<std::unique_ptr<ChildProcess>> bridge =
      ChildProcess::Start(RCODE_BRIDGE_BIN, std::move(o));
  ASSERT_TRUE(bridge.ok()) << bridge.status().ToString();
  v1::StatusReply st;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline) {
    if (GetStatus(daemon.channel(), kPkiViewerToken, &st).ok() && st.robot_linked())
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(st.robot_linked());
  (*bridge)->Signal(SIGTERM);
  EXPECT_EQ((*bridge)->Wait(), 0);
  EXPECT_EQ(daemon.Stop(), 0);
}

// A context of clients.toml carries the address, the TLS files and the
// token, its paths relative to the file; a flag still wins over it.
TEST(DaemonTlsTest, AContextCarriesTheTlsFilesAndTheToken) {
  Pki pki;
  ASSERT_TRUE(pki.ok()) << pki.error();
  Daemon daemon(TlsOptions(pki, /*client_ca=*/true));
  ASSERT_TRUE(daemon.ok());
  std::ofstream(pki.P("clients.toml"))
      << "current_context = \"lab\"\n[contexts.lab]\naddr = \"localhost:" << daemon.port()
      << "\"\ntls = true\nca_file = \"ca.pem\"\ncert = \"client.pem\"\n"
         "key = \"client.key\"\ntoken_file = \"op.token\"\n";
  // From another directory, so that only the file's own directory can make
  // the relative paths work.
  const std::string ctl =
      "cd / && env -u AIBO_ADDR -u AIBO_TOKEN_FILE AIBO_CLIENTS_CONFIG=" +
      pki.P("clients.toml") + " " + AIBOCTL_BIN + " --timeout 5 ";
  std::string out;
  EXPECT_EQ(RunShell(ctl + "mode set teach", &out), 0) << out;
  v1::StatusReply st;
  ASSERT_TRUE(GetStatus(daemon.channel(), kPkiViewerToken, &st).ok());
  EXPECT_EQ(st.mode(), "teach");
  // --cert over the context's: another CA's certificate is refused.
  EXPECT_EQ(RunShell(ctl + "--cert " + pki.P("stranger.pem") + " --key " +
                         pki.P("stranger.key") + " status",
                     &out),
            1)
      << out;
  EXPECT_EQ(daemon.Stop(), 0);
}

}  // namespace
}  // namespace aibo::testing
