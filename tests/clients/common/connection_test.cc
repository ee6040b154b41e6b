// The channel factory against real parts: a gRPC server on a Unix socket in a
// temporary directory (the standard health service), and TLS files made with
// the openssl command line.
#include "clients/common/connection.h"

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <gtest/gtest.h>

#include <fstream>
#include <memory>
#include <string>

#include "aibo/v1/control.grpc.pb.h"
#include "clients/common/resolve_connection.h"
#include "tests/integration/daemon_harness.h"
#include "tests/integration/pki.h"

namespace aibo::clients {
namespace {

using ::testing::HasSubstr;
using testing::Pki;
using testing::TempDir;

// An in-process server answering grpc.health.v1 on `address` (and Control
// with UNIMPLEMENTED: gRPC serves the default health service only beside a
// synchronous service of the program's own).
std::unique_ptr<grpc::Server> ServeHealth(const std::string& address) {
  static v1::Control::Service control;
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  builder.RegisterService(&control);
  builder.AddListeningPort(address, grpc::InsecureServerCredentials());
  return builder.BuildAndStart();
}

// The server's health through `channel`; nullopt with the failure in *error.
std::optional<testing::Health> HealthOf(const std::shared_ptr<grpc::Channel>& channel,
                                        std::string* error) {
  grpc::Status call;
  std::optional<testing::Health> h =
      testing::CheckHealth(channel, &call, std::chrono::seconds(10));
  *error = call.error_message();
  return h;
}

TEST(ConnectionTest, ReachesAServerOnAUnixSocketByEitherSpelling) {
  TempDir dir("connection-unix");
  const std::string path = dir.Path("aibod.sock");
  auto server = ServeHealth("unix:" + path);
  ASSERT_NE(server, nullptr);
  for (const std::string& addr : {"unix:" + path, "unix://" + path}) {
    ConnectionOptions o;
    o.addr = addr;
    StatusOr<Connection> c = Connection::Open(o);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    std::string error;
    EXPECT_EQ(HealthOf(c->NewChannel(), &error), testing::Health::kServing)
        << addr << ": " << error;
  }
  server->Shutdown();
}

TEST(ConnectionTest, WithNoAddressTheLocalSocketIsUsed) {
  TempDir dir("connection-unix");
  const std::string path = dir.Path("aibod.sock");
  auto server = ServeHealth("unix:" + path);
  ASSERT_NE(server, nullptr);
  ResolveOptions r;
  r.getenv = [&](const std::string& name) -> std::optional<std::string> {
    if (name == "AIBO_SOCKET") return path;
    if (name == "AIBO_CLIENTS_CONFIG") return dir.Path("none.toml");
    return std::nullopt;
  };
  r.local_sockets = {};
  StatusOr<Connection> c = OpenConnection({}, r);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->address(), "unix:" + path);
  std::string error;
  EXPECT_EQ(HealthOf(c->NewChannel(), &error), testing::Health::kServing) << error;
  // Unreachable, the advice names every address tried.
  const std::string advice =
      c->Advice(grpc::Status(grpc::StatusCode::UNAVAILABLE, "connection refused"));
  EXPECT_THAT(advice, HasSubstr("unix:" + path + " then " + kDefaultTcpAddr));
  server->Shutdown();
}

TEST(ConnectionTest, PlainTcpOffLoopbackIsRefusedBeforeConnecting) {
  ConnectionOptions o;
  o.addr = "192.0.2.7:50051";
  StatusOr<Connection> c = Connection::Open(o);
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status().message(), HasSubstr("TLS is required"));
  o.tls = true;
  EXPECT_TRUE(Connection::Open(o).ok());  // the system's roots
}

TEST(ConnectionTest, TheTokenGoesOnEveryCall) {
  TempDir dir("connection-token");
  std::ofstream(dir.Path("t")) << "# comment\nviewer abc-123\n";
  ConnectionOptions o;
  o.addr = "127.0.0.1:1";
  o.token_file = dir.Path("t");
  o.token = "ignored-when-a-file-is-named";
  StatusOr<Connection> c = Connection::Open(o);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->token(), "abc-123");
  o.token_file = dir.Path("missing");
  EXPECT_EQ(Connection::Open(o).status().code(), StatusCode::kNotFound);
}

TEST(ConnectionTest, TlsFilesAreCheckedAndNamed) {
  Pki pki;
  ASSERT_TRUE(pki.ok()) << pki.error();
  ConnectionOptions o;
  o.addr = "localhost:1";
  o.ca_file = pki.P("ca.pem");  // implies TLS
  o.cert = pki.P("client.pem");
  o.key = pki.P("client.key");
  StatusOr<Connection> c = Connection::Open(o);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(c->tls());

  const auto error = [](ConnectionOptions x) {
    return Connection::Open(std::move(x)).status().message();
  };
  ConnectionOptions mismatch = o;
  mismatch.key = pki.P("server.key");
  EXPECT_THAT(error(mismatch),
              HasSubstr("'" + pki.P("client.pem") + "' does not match the key --key '" +
                        pki.P("server.key") + "'"));
  ConnectionOptions no_key = o;
  no_key.key = "";
  EXPECT_THAT(error(no_key), HasSubstr("without --key"));
  ConnectionOptions no_cert = o;
  no_cert.cert = "";
  EXPECT_THAT(error(no_cert), HasSubstr("without --cert"));
  ConnectionOptions not_pem = o;
  not_pem.ca_file = pki.P("op.token");
  EXPECT_THAT(error(not_pem), HasSubstr("--ca-file '" + pki.P("op.token") +
                                        "' holds no PEM certificate"));
  ConnectionOptions key_as_cert = o;
  key_as_cert.cert = pki.P("client.key");
  EXPECT_THAT(error(key_as_cert), HasSubstr("holds no PEM certificate"));
  ConnectionOptions missing = o;
  missing.ca_file = pki.P("absent.pem");
  EXPECT_EQ(Connection::Open(missing).status().code(), StatusCode::kNotFound);
  EXPECT_THAT(error(missing), HasSubstr(pki.P("absent.pem")));
}

TEST(ConnectionTest, AdviceNamesAMissingClientCertificate) {
  ConnectionOptions o;
  o.addr = "localhost:1";
  o.tls = true;
  StatusOr<Connection> c = Connection::Open(o);
  ASSERT_TRUE(c.ok());
  EXPECT_THAT(c->Advice(grpc::Status(grpc::StatusCode::UNAVAILABLE,
                                     "ipv4:127.0.0.1:1: Socket closed")),
              HasSubstr("the server wants a client certificate: pass --cert/--key"));
  EXPECT_EQ(c->Advice(grpc::Status(grpc::StatusCode::PERMISSION_DENIED, "no")), "");
}

}  // namespace
}  // namespace aibo::clients
