#include "tests/integration/pki.h"

#include <sys/stat.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace aibo::testing {
namespace {

void WritePrivate(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  chmod(path.c_str(), 0600);
}

}  // namespace

int RunShell(const std::string& command, std::string* output) {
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

Pki::Pki(const std::string& extra_ip) {
  const std::string key = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
  const auto ca = [&](const std::string& name, const std::string& cn) {
    return Ssl("req -x509 " + key + " -keyout " + P(name + ".key") + " -out " +
               P(name + ".pem") + " -days 2 -subj /CN=" + cn);
  };
  ok_ = ca("ca", "aibo-test-ca") &&
        Leaf("server", "ca", "/CN=localhost",
             "subjectAltName=IP:127.0.0.1,DNS:localhost" +
                 (extra_ip.empty() ? "" : ",IP:" + extra_ip) +
                 "\nextendedKeyUsage=serverAuth") &&
        Leaf("client", "ca", "/CN=aibo-test-client", "extendedKeyUsage=clientAuth") &&
        // A second CA that signed nothing aibod knows, and a client of it.
        ca("other", "aibo-other-ca") &&
        Leaf("stranger", "other", "/CN=aibo-stranger", "extendedKeyUsage=clientAuth");
  WritePrivate(P("tokens"), std::string("operator ") + kPkiOperatorToken + "\nviewer " +
                                kPkiViewerToken + "\nrobot " + kPkiRobotToken + "\n");
  WritePrivate(P("op.token"), std::string(kPkiOperatorToken) + "\n");
  WritePrivate(P("robot.token"), std::string(kPkiRobotToken) + "\n");
}

std::string Pki::Pem(const std::string& name) const { return ReadText(P(name)); }

std::string Pki::Toml(bool client_ca) const {
  std::string t = "\n[security]\ntls_cert = \"" + P("server.pem") + "\"\ntls_key = \"" +
                  P("server.key") + "\"\n";
  if (client_ca) t += "tls_client_ca = \"" + P("ca.pem") + "\"\n";
  return t;
}

std::shared_ptr<grpc::ChannelCredentials> Pki::Credentials(bool client_cert) const {
  grpc::SslCredentialsOptions o;
  o.pem_root_certs = Pem("ca.pem");
  if (client_cert) {
    o.pem_private_key = Pem("client.key");
    o.pem_cert_chain = Pem("client.pem");
  }
  return grpc::SslCredentials(o);
}

bool Pki::Ssl(const std::string& args) {
  std::string out;
  if (RunShell("openssl " + args, &out) == 0) return true;
  error_ = "openssl " + args + ": " + out;
  return false;
}

bool Pki::Leaf(const std::string& name, const std::string& ca, const std::string& subject,
               const std::string& ext) {
  std::ofstream(P(name + ".ext")) << ext << "\n";
  return Ssl("req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout " +
             P(name + ".key") + " -out " + P(name + ".csr") + " -subj " + subject) &&
         Ssl("x509 -req -in " + P(name + ".csr") + " -CA " + P(ca + ".pem") + " -CAkey " +
             P(ca + ".key") + " -CAcreateserial -days 2 -out " + P(name + ".pem") +
             " -extfile " + P(name + ".ext"));
}

}  // namespace aibo::testing
