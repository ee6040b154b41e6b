// Certificates for TLS tests, made with the openssl command line in a
// temporary directory: a CA (ca.pem, ca.key), a server certificate for
// 127.0.0.1, localhost and an optional extra address (server.pem/.key), a client
// certificate it signed (client.pem/.key), a second CA that signed nothing aibod knows
// (other.pem) and a client certificate that CA signed (stranger.pem/.key); and token
// files: "tokens" (aibod's: operator, viewer and robot), "op.token" and
// "robot.token".
//
// Not thread-safe; one per test.
#ifndef AIBO_TESTS_INTEGRATION_PKI_H_
#define AIBO_TESTS_INTEGRATION_PKI_H_

#include <grpcpp/security/credentials.h>

#include <memory>
#include <string>

#include "tests/integration/daemon_harness.h"

namespace aibo::testing {

inline constexpr char kPkiOperatorToken[] = "op-secret-0123456789";
inline constexpr char kPkiViewerToken[] = "view-secret-0123456789";
inline constexpr char kPkiRobotToken[] = "robot-secret-0123456789";

// Runs a shell command; its exit code and (stdout + stderr) output.
int RunShell(const std::string& command, std::string* output = nullptr);

class Pki {
 public:
  // The server certificate is also valid for `extra_ip` when given (a
  // non-loopback address of this host, for a client from "another machine").
  explicit Pki(const std::string& extra_ip = "");
  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  std::string P(const std::string& name) const { return dir_.Path(name); }
  std::string Pem(const std::string& name) const;

  // The [security] table serving TLS, optionally requiring client certificates
  // signed by the CA.
  std::string Toml(bool client_ca) const;
  // Trusting the CA; with the client certificate when `client_cert`.
  std::shared_ptr<grpc::ChannelCredentials> Credentials(bool client_cert) const;

 private:
  bool Ssl(const std::string& args);
  bool Leaf(const std::string& name, const std::string& ca, const std::string& subject,
            const std::string& ext);

  TempDir dir_{"aibod-tls"};
  bool ok_ = false;
  std::string error_;
};

}  // namespace aibo::testing

#endif  // AIBO_TESTS_INTEGRATION_PKI_H_
