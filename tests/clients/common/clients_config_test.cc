// clients.toml: contexts, relative paths, the errors, and use-context's
// rewrite, on real files in a temporary directory.
#include "clients/common/clients_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "tests/integration/daemon_harness.h"

namespace aibo::clients {
namespace {

using ::testing::HasSubstr;
using testing::TempDir;

std::string Read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Write(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

Getenv Env(std::map<std::string, std::string> vars) {
  return [vars](const std::string& name) -> std::optional<std::string> {
    auto it = vars.find(name);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  };
}

constexpr char kTwoContexts[] =
    "# my contexts\n"
    "current_context = \"lab\"\n"
    "\n"
    "[contexts.lab]\n"
    "addr = \"lab-pc.example.org:50051\"  # the lab PC\n"
    "tls = true\n"
    "ca_file = \"lab-ca.pem\"\n"
    "cert = \"/abs/me.pem\"\n"
    "key = \"keys/me.key\"\n"
    "token_file = \"../lab.token\"\n"
    "\n"
    "[contexts.local]\n"
    "addr = \"unix:/run/aibod/aibod.sock\"\n";

TEST(ClientsConfigTest, FindsTheFileAsXdgSays) {
  EXPECT_EQ(ClientsConfigPath(Env({{"AIBO_CLIENTS_CONFIG", "/x/c.toml"},
                                   {"XDG_CONFIG_HOME", "/cfg"},
                                   {"HOME", "/home/me"}})),
            "/x/c.toml");
  EXPECT_EQ(ClientsConfigPath(Env({{"XDG_CONFIG_HOME", "/cfg"}, {"HOME", "/home/me"}})),
            "/cfg/aibo-learn/clients.toml");
  EXPECT_EQ(ClientsConfigPath(Env({{"HOME", "/home/me"}})),
            "/home/me/.config/aibo-learn/clients.toml");
  EXPECT_EQ(ClientsConfigPath(Env({})), "");
}

TEST(ClientsConfigTest, ReadsContextsWithPathsRelativeToTheFile) {
  TempDir dir("clients-config");
  const std::string path = Write(dir.Path("clients.toml"), kTwoContexts);
  StatusOr<ClientsConfig> c = LoadClientsConfig(path);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(c->exists);
  EXPECT_EQ(c->current_context, "lab");
  ASSERT_EQ(c->contexts.size(), 2u);
  const ClientsContext& lab = c->contexts.at("lab");
  EXPECT_EQ(lab.addr, "lab-pc.example.org:50051");
  EXPECT_EQ(lab.tls, true);
  EXPECT_EQ(lab.ca_file, dir.Path("lab-ca.pem"));
  EXPECT_EQ(lab.cert, "/abs/me.pem");
  EXPECT_EQ(lab.key, dir.Path("keys/me.key"));
  const std::string parent = dir.path().substr(0, dir.path().rfind('/'));
  EXPECT_EQ(lab.token_file, parent + "/lab.token");
  const ClientsContext& local = c->contexts.at("local");
  EXPECT_EQ(local.addr, "unix:/run/aibod/aibod.sock");
  EXPECT_FALSE(local.tls.has_value());
  EXPECT_FALSE(local.token_file.has_value());
}

TEST(ClientsConfigTest, AMissingFileHasNoContexts) {
  TempDir dir("clients-config");
  StatusOr<ClientsConfig> c = LoadClientsConfig(dir.Path("absent.toml"));
  ASSERT_TRUE(c.ok());
  EXPECT_FALSE(c->exists);
  EXPECT_TRUE(c->contexts.empty());
}

TEST(ClientsConfigTest, ErrorsNameTheFileTheKeyAndTheLine) {
  struct Case {
    const char* text;
    const char* wants;
  } cases[] = {
      {"[contexts.lab]\nadr = \"x:1\"\n", "contexts.lab.adr"},
      {"[contexts.lab]\ntls = \"yes\"\n", "contexts.lab.tls: expected true or false"},
      {"[contexts.lab]\naddr = 50051\n", "contexts.lab.addr: expected a string"},
      {"current_context = 3\n", "current_context: expected a string"},
      {"current-context = \"lab\"\n", "current-context"},
      {"contexts = 1\n", "contexts: expected tables"},
      {"[contexts]\nlab = 1\n", "contexts.lab: expected a table"},
      {"current_context = \"nope\"\n[contexts.lab]\n", "no context nope"},
      {"[contexts.lab\n", ":1:"},
  };
  TempDir dir("clients-config");
  for (const Case& c : cases) {
    const std::string path = Write(dir.Path("clients.toml"), c.text);
    StatusOr<ClientsConfig> config = LoadClientsConfig(path);
    ASSERT_FALSE(config.ok()) << c.text;
    EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(config.status().message(), HasSubstr(path)) << c.text;
    EXPECT_THAT(config.status().message(), HasSubstr(c.wants)) << c.text;
  }
  const std::string two = Write(dir.Path("line.toml"), "\n\n[contexts.lab]\nbogus = 1\n");
  EXPECT_THAT(LoadClientsConfig(two).status().message(), HasSubstr(two + ":4:"));
}

TEST(ClientsConfigTest, UseContextRewritesOnlyTheCurrentContextLine) {
  TempDir dir("clients-config");
  const std::string path = Write(dir.Path("clients.toml"), kTwoContexts);
  chmod(path.c_str(), 0640);
  ASSERT_TRUE(UseClientsContext(path, "local").ok());
  std::string want = kTwoContexts;
  want.replace(want.find("\"lab\""), 5, "\"local\"");
  EXPECT_EQ(Read(path), want);
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u);  // the file's own mode is kept
  EXPECT_EQ(LoadClientsConfig(path)->current_context, "local");

  // A file without the line gets one at the top.
  const std::string bare = Write(dir.Path("bare.toml"), "[contexts.a]\naddr = \"x:1\"\n");
  ASSERT_TRUE(UseClientsContext(bare, "a").ok());
  EXPECT_EQ(Read(bare), "current_context = \"a\"\n[contexts.a]\naddr = \"x:1\"\n");
}

TEST(ClientsConfigTest, UseContextRefusesAnUnknownNameAndLeavesTheFile) {
  TempDir dir("clients-config");
  const std::string path = Write(dir.Path("clients.toml"), kTwoContexts);
  const Status s = UseClientsContext(path, "office");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("no context office"));
  EXPECT_THAT(s.message(), HasSubstr(path));
  EXPECT_EQ(Read(path), kTwoContexts);
}

TEST(ClientsConfigTest, UseContextCreatesAMissingFilePrivate) {
  TempDir dir("clients-config");
  const std::string path = dir.Path("aibo-learn/clients.toml");
  ASSERT_TRUE(UseClientsContext(path, "lab").ok());
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  StatusOr<ClientsConfig> c = LoadClientsConfig(path);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->current_context, "lab");
  EXPECT_EQ(c->contexts.count("lab"), 1u);
}

}  // namespace
}  // namespace aibo::clients
