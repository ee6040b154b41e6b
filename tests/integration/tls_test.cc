// aibod serving TLS with bearer tokens: a CA, a server certificate for
// 127.0.0.1/localhost and a client certificate are made with the openssl
// command line; gRPC clients and aiboctl connect with and without them.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/integration/daemon_harness.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using ::testing::HasSubstr;

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs a shell command; its exit code and (stdout + stderr) output.
int RunShell(const std::string& command, std::string* output = nullptr) {
  std::string text;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) text.append(buf.data(), n);
  const int status = pclose(p);
  if (output != nullptr) *output = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A CA, a server certificate (127.0.0.1, localhost) and a client certificate
// signed by it, and a token file, in a temporary directory.
class Pki {
 public:
  Pki() {
    const std::string key = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
    ok_ = Ssl("req -x509 " + key + " -keyout " + P("ca.key") + " -out " + P("ca.pem") +
              " -days 2 -subj /CN=aibo-test-ca") &&
          Leaf("server", "/CN=localhost",
               "subjectAltName=IP:127.0.0.1,DNS:localhost\nextendedKeyUsage=serverAuth") &&
          Leaf("client", "/CN=aibo-test-client", "extendedKeyUsage=clientAuth") &&
          // A second CA that signed nothing aibod knows.
          Ssl("req -x509 " + key + " -keyout " + P("other.key") + " -out " +
              P("other.pem") + " -days 2 -subj /CN=aibo-other-ca");
    std::ofstream(P("tokens")) << "operator op-secret-0123456789\nviewer view-secret-0123456789\n";
    chmod(P("tokens").c_str(), 0600);
    std::ofstream(P("op.token")) << "op-secret-0123456789\n";
    chmod(P("op.token").c_str(), 0600);
  }
  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  std::string P(const std::string& name) const { return dir_.Path(name); }
  std::string Pem(const std::string& name) const { return ReadText(P(name)); }

  // The [security] table serving TLS, optionally requiring client certificates.
  std::string Toml(bool client_ca) const {
    std::string t = "\n[security]\ntls_cert = \"" + P("server.pem") + "\"\ntls_key = \"" +
                    P("server.key") + "\"\n";
    if (client_ca) t += "tls_client_ca = \"" + P("ca.pem") + "\"\n";
    return t;
  }
  std::shared_ptr<grpc::ChannelCredentials> Credentials(bool client_cert) const {
    grpc::SslCredentialsOptions o;
    o.pem_root_certs = Pem("ca.pem");
    if (client_cert) {
      o.pem_private_key = Pem("client.key");
      o.pem_cert_chain = Pem("client.pem");
    }
    return grpc::SslCredentials(o);
  }

 private:
  bool Ssl(const std::string& args) {
    std::string out;
    if (RunShell("openssl " + args, &out) == 0) return true;
    error_ = "openssl " + args + ": " + out;
    return false;
  }
  bool Leaf(const std::string& name, const std::string& subject, const std::string& ext) {
    std::ofstream(P(name + ".ext")) << ext << "\n";
    return Ssl("req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout " +
               P(name + ".key") + " -out " + P(name + ".csr") + " -subj " + subject) &&
           Ssl("x509 -req -in " + P(name + ".csr") + " -CA " + P("ca.pem") + " -CAkey " +
               P("ca.key") + " -CAcreateserial -days 2 -out " + P(name + ".pem") +
               " -extfile " + P(name + ".ext"));
  }

  TempDir dir_{"aibod-tls"};
  bool ok_ = false;
  std::string error_;
};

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
  s = GetStatus(Channel(daemon, grpc::InsecureChannelCredentials()), "view-secret-0123456789");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  // Nor does a client that trusts another CA.
  grpc::SslCredentialsOptions other;
  other.pem_root_certs = pki.Pem("other.pem");
  s = GetStatus(Channel(daemon, grpc::SslCredentials(other)), "view-secret-0123456789");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();

  // aiboctl --tls --ca-file, by address and by the certificate's DNS name.
  const std::string ctl = std::string(AIBOCTL_BIN) + " --tls --ca-file " + pki.P("ca.pem") +
                          " --token-file " + pki.P("op.token");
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
  s = GetStatus(Channel(daemon, pki.Credentials(/*client_cert=*/false)), "view-secret-0123456789");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  EXPECT_EQ(daemon.Stop(), 0);
}

}  // namespace
}  // namespace aibo::testing
