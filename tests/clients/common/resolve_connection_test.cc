// How flags, the environment and clients.toml combine into one connection:
// flags > environment > context > defaults, field by field.
#include "clients/common/resolve_connection.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <fstream>
#include <map>
#include <string>

#include "tests/integration/daemon_harness.h"

namespace aibo::clients {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::TempDir;

class ResolveConnectionTest : public ::testing::Test {
 protected:
  ResolveConnectionTest() {
    std::ofstream(dir_.Path("clients.toml"))
        << "current_context = \"lab\"\n"
           "[contexts.lab]\n"
           "addr = \"lab-pc:50051\"\ntls = true\nca_file = \"ca.pem\"\n"
           "cert = \"me.pem\"\nkey = \"me.key\"\ntoken_file = \"lab.token\"\n"
           "[contexts.bare]\n";
    env_["AIBO_CLIENTS_CONFIG"] = dir_.Path("clients.toml");
  }
  StatusOr<ConnectionOptions> Resolve(const ConnectionFlags& flags) {
    ResolveOptions o;
    o.getenv = [this](const std::string& name) -> std::optional<std::string> {
      auto it = env_.find(name);
      if (it == env_.end()) return std::nullopt;
      return it->second;
    };
    o.local_sockets = {dir_.Path("absent.sock")};
    return ResolveConnection(flags, o);
  }

  TempDir dir_{"resolve-connection"};
  std::map<std::string, std::string> env_;
};

TEST_F(ResolveConnectionTest, TheCurrentContextFillsWhatNothingElseSays) {
  StatusOr<ConnectionOptions> c = Resolve({});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->context, "lab");
  EXPECT_EQ(c->addr, "lab-pc:50051");
  EXPECT_THAT(c->addr_source, HasSubstr("context 'lab'"));
  EXPECT_TRUE(c->tls);
  EXPECT_EQ(c->ca_file, dir_.Path("ca.pem"));
  EXPECT_EQ(c->cert, dir_.Path("me.pem"));
  EXPECT_EQ(c->key, dir_.Path("me.key"));
  EXPECT_EQ(c->token_file, dir_.Path("lab.token"));
  EXPECT_TRUE(c->fallback_addrs.empty());
}

TEST_F(ResolveConnectionTest, EnvironmentBeatsTheContextAndFlagsBeatBoth) {
  env_["AIBO_ADDR"] = "env-host:1";
  env_["AIBO_CA_FILE"] = "/env/ca.pem";
  env_["AIBO_CERT"] = "/env/c.pem";
  env_["AIBO_KEY"] = "/env/c.key";
  env_["AIBO_TOKEN_FILE"] = "/env/token";
  StatusOr<ConnectionOptions> c = Resolve({});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->addr, "env-host:1");
  EXPECT_EQ(c->addr_source, "AIBO_ADDR");
  EXPECT_EQ(c->ca_file, "/env/ca.pem");
  EXPECT_EQ(c->cert, "/env/c.pem");
  EXPECT_EQ(c->key, "/env/c.key");
  EXPECT_EQ(c->token_file, "/env/token");

  ConnectionFlags f;
  f.addr = "flag-host:2";
  f.ca_file = "/flag/ca.pem";
  f.cert = "/flag/c.pem";
  f.key = "/flag/c.key";
  f.token_file = "/flag/token";
  c = Resolve(f);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->addr, "flag-host:2");
  EXPECT_EQ(c->addr_source, "--addr");
  EXPECT_EQ(c->ca_file, "/flag/ca.pem");
  EXPECT_EQ(c->cert, "/flag/c.pem");
  EXPECT_EQ(c->key, "/flag/c.key");
  EXPECT_EQ(c->token_file, "/flag/token");
}

TEST_F(ResolveConnectionTest, ATokenInTheEnvironmentBeatsTheContextsFile) {
  env_["AIBO_TOKEN"] = "secret-from-env";
  StatusOr<ConnectionOptions> c = Resolve({});
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->token, "secret-from-env");
  EXPECT_EQ(c->token_file, "");
  env_["AIBO_TOKEN_FILE"] = "/env/token";  // a file, named, wins over the value
  c = Resolve({});
  EXPECT_EQ(c->token_file, "/env/token");
}

TEST_F(ResolveConnectionTest, ContextIsChosenByFlagThenEnvironmentThenTheFile) {
  env_["AIBO_CONTEXT"] = "bare";
  StatusOr<ConnectionOptions> c = Resolve({});
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->context, "bare");
  EXPECT_FALSE(c->tls);
  ConnectionFlags f;
  f.context = "lab";
  c = Resolve(f);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->context, "lab");
  EXPECT_TRUE(c->tls);
}

TEST_F(ResolveConnectionTest, AnUnknownContextNamesItAndTheFile) {
  ConnectionFlags f;
  f.context = "office";
  StatusOr<ConnectionOptions> c = Resolve(f);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(c.status().message(), HasSubstr("--context"));
  EXPECT_THAT(c.status().message(), HasSubstr("office"));
  EXPECT_THAT(c.status().message(), HasSubstr(dir_.Path("clients.toml")));
  env_["AIBO_CLIENTS_CONFIG"] = dir_.Path("none.toml");
  c = Resolve(f);
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status().message(), HasSubstr("there is no clients' config file"));
}

TEST_F(ResolveConnectionTest, ABadAiboTlsIsNamed) {
  env_["AIBO_TLS"] = "maybe";
  StatusOr<ConnectionOptions> c = Resolve({});
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status().message(), HasSubstr("AIBO_TLS=maybe"));
  env_["AIBO_TLS"] = "0";  // the environment turns off the context's TLS
  c = Resolve({});
  ASSERT_TRUE(c.ok());
  EXPECT_FALSE(c->tls);
  ConnectionFlags f;
  f.tls = true;
  EXPECT_TRUE(Resolve(f)->tls);
}

TEST_F(ResolveConnectionTest, NoAddressTriesTheLocalSocketThenLoopback) {
  env_["AIBO_CONTEXT"] = "bare";
  StatusOr<ConnectionOptions> c = Resolve({});
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->addr, kDefaultTcpAddr);
  EXPECT_TRUE(c->fallback_addrs.empty());
  EXPECT_THAT(c->addr_source, HasSubstr("no socket at " + dir_.Path("absent.sock")));

  // A path that exists but is no socket is passed over.
  std::ofstream(dir_.Path("file.sock")) << "x";
  env_["AIBO_SOCKET"] = dir_.Path("file.sock");
  EXPECT_EQ(Resolve({})->addr, kDefaultTcpAddr);

  const std::string path = dir_.Path("aibod.sock");
  const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un sa{};
  sa.sun_family = AF_UNIX;
  path.copy(sa.sun_path, sizeof(sa.sun_path) - 1);
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&sa), sizeof(sa)), 0);
  close(fd);
  for (const std::string& v : {path, "unix:" + path}) {
    env_["AIBO_SOCKET"] = v;
    c = Resolve({});
    ASSERT_TRUE(c.ok());
    EXPECT_EQ(c->addr, "unix:" + path);
    EXPECT_THAT(c->fallback_addrs, ElementsAre(kDefaultTcpAddr));
  }
}

}  // namespace
}  // namespace aibo::clients
