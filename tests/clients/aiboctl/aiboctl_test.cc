// aiboctl against the real aibod (started by the integration harness) on
// loopback: in-process through Run(), and as a process for stdout/stderr/exit.
#include "clients/aiboctl/aiboctl.h"

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "aibo/v1/control.grpc.pb.h"
#include "common/child_process.h"
#include "tests/integration/daemon_harness.h"

namespace aibo::aiboctl {
namespace {

using aibo::testing::Daemon;
using aibo::testing::DaemonOptions;
using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::Not;

struct Result {
  int code = -1;
  std::string out;
  std::string err;
};

// Runs aiboctl in-process with only `env` as its environment.
Result Ctl(const std::vector<std::string>& args,
           const std::map<std::string, std::string>& env = {}) {
  std::ostringstream out, err;
  Options options;
  options.getenv = [env](const std::string& name) -> std::optional<std::string> {
    auto it = env.find(name);
    if (it == env.end()) return std::nullopt;
    return it->second;
  };
  Result r;
  r.code = Run(args, out, err, options);
  r.out = out.str();
  r.err = err.str();
  return r;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs the real binary with stdout and stderr captured separately; `env`
// ("NAME=value") is added to the test's environment without its AIBO_*
// variables and XDG_CONFIG_HOME.
Result RunBinary(const std::vector<std::string>& args, const std::string& dir,
                 const std::vector<std::string>& env = {}) {
  const std::string out_path = dir + "/ctl.out", err_path = dir + "/ctl.err";
  std::filesystem::remove(out_path);
  std::filesystem::remove(err_path);
  ChildOptions o;
  o.args = args;
  o.stdout_to = ChildOptions::Stdout::kFile;
  o.stdout_path = out_path;
  o.stderr_path = err_path;
  // The test's own address, token and contexts must not leak into the run.
  o.environment.emplace();
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string_view var(*e);
    if (!var.starts_with("AIBO_") && !var.starts_with("XDG_CONFIG_HOME="))
      o.environment->emplace_back(var);
  }
  o.environment->insert(o.environment->end(), env.begin(), env.end());
  Result r;
  StatusOr<std::unique_ptr<ChildProcess>> child = ChildProcess::Start(AIBOCTL_BIN, o);
  if (!child.ok()) {
    r.code = -1;
    r.err = child.status().ToString();
    return r;
  }
  const int code = (*child)->Wait();
  r.code = code < 0 ? -1 : code;
  r.out = ReadFile(out_path);
  r.err = ReadFile(err_path);
  return r;
}

class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/aiboctl-test-XXXXXX";
    path_ = mkdtemp(tmpl);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  std::string Write(const std::string& name, const std::string& text) const {
    const std::string p = path_ + "/" + name;
    std::ofstream(p) << text;
    chmod(p.c_str(), 0600);
    return p;
  }

 private:
  std::string path_;
};

// A privileged port no test machine serves on loopback.
constexpr char kNoServer[] = "127.0.0.1:1";

class AiboctlTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(daemon_.ok()); }
  std::vector<std::string> With(std::vector<std::string> args) {
    args.insert(args.begin(), {"--addr", daemon_.address()});
    return args;
  }
  Daemon daemon_;
};

TEST_F(AiboctlTest, StatusText) {
  Result r = Ctl(With({"status"}));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("mode"));
  EXPECT_THAT(r.out, HasSubstr("table states"));
  EXPECT_THAT(r.out, HasSubstr("store"));
  // Nothing judged yet: the prior of one wrong judgement in ten.
  EXPECT_THAT(r.out,
              HasSubstr("consistency 0.90 (0 of 0 repeated judgements disagreed)"));
  EXPECT_THAT(r.out, HasSubstr("ends an episode by itself once"));
  EXPECT_EQ(r.err, "");
}

TEST_F(AiboctlTest, StatusJson) {
  Result r = Ctl(With({"-o", "json", "status"}));
  ASSERT_EQ(r.code, 0) << r.err;
  json j = json::parse(r.out);
  EXPECT_TRUE(j["mode"].is_string());
  EXPECT_TRUE(j["robot"]["linked"].is_boolean());
  EXPECT_FALSE(j["robot"]["linked"].get<bool>());
  EXPECT_TRUE(j["table_states"].is_number_unsigned());
  EXPECT_TRUE(j["reward_entries"]["positive_final"].is_number());
  EXPECT_DOUBLE_EQ(j["person"]["consistency"].get<double>(), 0.9);
  EXPECT_EQ(j["person"]["repeated_judgements"], 0);
  EXPECT_TRUE(j["person"]["lead_to_end"].is_number_integer());
  EXPECT_TRUE(j["fingerprint"].is_string());
  EXPECT_TRUE(j["uptime_s"].is_number());
}

TEST_F(AiboctlTest, HealthTextAndJson) {
  Result text = Ctl(With({"health"}));
  EXPECT_EQ(text.code, 0) << text.err;
  EXPECT_EQ(text.out, "SERVING\n");
  Result js = Ctl(With({"health", "-o", "json"}));
  ASSERT_EQ(js.code, 0) << js.err;
  EXPECT_EQ(json::parse(js.out), json({{"service", ""}, {"status", "SERVING"}}));
  Result unknown = Ctl(With({"health", "--service", "no.such.Service"}));
  EXPECT_EQ(unknown.code, 1);
  EXPECT_THAT(unknown.err, HasSubstr("NOT_FOUND"));
}

TEST_F(AiboctlTest, ModeSetGetRoundTrip) {
  Result set = Ctl(With({"mode", "set", "teach"}));
  EXPECT_EQ(set.code, 0) << set.err;
  EXPECT_THAT(set.out, HasSubstr("teach (was "));
  Result get = Ctl(With({"mode", "get"}));
  EXPECT_EQ(get.code, 0) << get.err;
  EXPECT_EQ(get.out, "teach\n");
  Result js = Ctl(With({"-o", "json", "mode", "set", "idle"}));
  ASSERT_EQ(js.code, 0) << js.err;
  EXPECT_EQ(json::parse(js.out), json({{"mode", "idle"}, {"previous", "teach"}}));
  // Global options may also follow the subcommand.
  Result get2 = Ctl({"mode", "get", "--addr", daemon_.address(), "-o", "json"});
  ASSERT_EQ(get2.code, 0) << get2.err;
  EXPECT_EQ(json::parse(get2.out), json({{"mode", "idle"}}));
}

TEST_F(AiboctlTest, UnknownModeIsRejectedByTheCommandLine) {
  Result r = Ctl(With({"mode", "set", "flying"}));
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("flying"));
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(Ctl(With({"mode", "get"})).out, "idle\n");
}

TEST_F(AiboctlTest, PolicyForAGivenState) {
  Result r = Ctl(With({"-o", "json", "policy", "--state", "Pink_Ball=1,Distance=400",
                       "--memory", "sit_down"}));
  ASSERT_EQ(r.code, 0) << r.err;
  json j = json::parse(r.out);
  ASSERT_EQ(j["actions"].size(), 5u);
  double sum = 0;
  for (const auto& a : j["actions"]) {
    EXPECT_TRUE(a["name"].is_string());
    EXPECT_TRUE(a["q"].is_number());
    sum += a["probability"].get<double>();
  }
  EXPECT_NEAR(sum, 1.0, 1e-3);
  EXPECT_EQ(j["actions"][1]["name"], "sit_down");
  ASSERT_EQ(j["memory"].size(), 1u);
  EXPECT_EQ(j["memory"][0]["name"], "sit_down");
  EXPECT_EQ(j["memory"][0]["id"], j["actions"][1]["id"]);
  EXPECT_TRUE(j["state"].is_string());
  EXPECT_FALSE(j["visited"].get<bool>());
  EXPECT_TRUE(j["greedy"]["name"].is_string());
  EXPECT_EQ(j["bins"].size(), 2u);

  Result text = Ctl(With({"policy", "--state", "Pink_Ball=0,Distance=800"}));
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_THAT(text.out, HasSubstr("search_pink_ball"));
  EXPECT_THAT(text.out, HasSubstr("greedy: "));
  EXPECT_THAT(text.out, HasSubstr("* "));
}

TEST_F(AiboctlTest, PolicyArgumentErrors) {
  Result syntax = Ctl(With({"policy", "--state", "Pink_Ball"}));
  EXPECT_EQ(syntax.code, 2);
  EXPECT_THAT(syntax.err, HasSubstr("NAME=VALUE"));
  Result action = Ctl(
      With({"policy", "--state", "Pink_Ball=1,Distance=400", "--memory", "fly_away"}));
  EXPECT_EQ(action.code, 2);
  EXPECT_THAT(action.err, HasSubstr("known actions: do_nothing"));
  EXPECT_THAT(action.err,
              ::testing::StartsWith("aiboctl policy: error: --memory: unknown action "
                                    "'fly_away'; known actions: do_nothing, "));
  Result server = Ctl(With({"policy", "--state", "No_Such_Sensor=1"}));
  EXPECT_EQ(server.code, 1);
  EXPECT_THAT(server.err, HasSubstr("INVALID_ARGUMENT"));
  EXPECT_EQ(server.out, "");
}

TEST_F(AiboctlTest, WhyPrintsTheExplanation) {
  Result r = Ctl(With({"-o", "json", "why", "--state", "Pink_Ball=1,Distance=400"}));
  ASSERT_EQ(r.code, 0) << r.err;
  json j = json::parse(r.out);
  EXPECT_TRUE(j["explanation"].is_string());
  Result text = Ctl(With({"why", "--state", "Pink_Ball=1,Distance=400"}));
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_EQ(text.out,
            j["explanation"].get<std::string>() +
                (j["explanation"].get<std::string>().ends_with('\n') ? "" : "\n"));
}

// A state named by its key, as `rewards list` and `episodes show` print it, is
// the same state as the one given by its sensors and memory.
TEST_F(AiboctlTest, PolicyAndWhyByStateKey) {
  Result by_state = Ctl(With({"-o", "json", "policy", "--state",
                              "Pink_Ball=1,Distance=400", "--memory", "sit_down"}));
  ASSERT_EQ(by_state.code, 0) << by_state.err;
  const json state = json::parse(by_state.out);
  const std::string key = state["state"].get<std::string>();
  Result by_key = Ctl(With({"-o", "json", "policy", "--state-key", key}));
  ASSERT_EQ(by_key.code, 0) << by_key.err;
  EXPECT_EQ(json::parse(by_key.out), state);
  Result why_state =
      Ctl(With({"why", "--state", "Pink_Ball=1,Distance=400", "--memory", "sit_down"}));
  Result why_key = Ctl(With({"why", "--state-key", key}));
  ASSERT_EQ(why_key.code, 0) << why_key.err;
  EXPECT_EQ(why_key.out, why_state.out);

  Result not_a_number = Ctl(With({"why", "--state-key", "twelve"}));
  EXPECT_EQ(not_a_number.code, 2);
  EXPECT_THAT(not_a_number.err, HasSubstr("--state-key: 'twelve' is not a state key"));
  Result both = Ctl(With({"policy", "--state-key", key, "--state", "Pink_Ball=1"}));
  EXPECT_EQ(both.code, 2) << both.err;
  EXPECT_THAT(both.err, HasSubstr("excludes"));
  Result no_state = Ctl(With({"why", "--state-key", "18446744073709551615"}));
  EXPECT_EQ(no_state.code, 1);
  EXPECT_THAT(no_state.err, HasSubstr("INVALID_ARGUMENT"));
  EXPECT_THAT(no_state.err,
              HasSubstr("state_key: state key 18446744073709551615 is past this state "
                        "space's last state"));
}

TEST_F(AiboctlTest, WhyAmbiguousSaysWhenThereAreNone) {
  Result r = Ctl(With({"-o", "json", "why", "--ambiguous"}));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out),
            json({{"ambiguities", json::array()}, {"judgements", 0}, {"skipped", 0}}));
  Result text = Ctl(With({"why", "--ambiguous"}));
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_EQ(text.out, "no ambiguous states (0 judgements read)\n");
}

TEST_F(AiboctlTest, RewardsList) {
  Result r = Ctl(With({"-o", "json", "rewards", "list"}));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out), json({{"entries", json::array()}}));
  Result text = Ctl(With({"rewards", "list"}));
  EXPECT_EQ(text.code, 0);
  EXPECT_EQ(text.out, "");
  EXPECT_THAT(text.err, HasSubstr("no reward states"));
  Result del = Ctl(With({"rewards", "delete", "12345"}));
  EXPECT_EQ(del.code, 1);
  EXPECT_THAT(del.err, HasSubstr("12345"));
}

TEST_F(AiboctlTest, ParamsGetAndSet) {
  Result get = Ctl(With({"-o", "json", "params", "get"}));
  ASSERT_EQ(get.code, 0) << get.err;
  json j = json::parse(get.out);
  EXPECT_DOUBLE_EQ(j["alpha"].get<double>(), 0.3);
  EXPECT_EQ(j["memory_length"], 1);
  EXPECT_EQ(j["sensors"].size(), 2u);
  // A live change is applied (and logged), and shows in what aibod answers.
  Result set = Ctl(With({"-o", "json", "params", "set", "--alpha", "0.25"}));
  ASSERT_EQ(set.code, 0) << set.err;
  EXPECT_DOUBLE_EQ(json::parse(set.out)["alpha"].get<double>(), 0.25);
  Result again = Ctl(With({"-o", "json", "params", "get"}));
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_DOUBLE_EQ(json::parse(again.out)["alpha"].get<double>(), 0.25);
  // Out of range: the server's message names the field; exit 1, nothing printed.
  Result bad = Ctl(With({"params", "set", "--gamma", "3"}));
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(bad.err, HasSubstr("gamma"));
  EXPECT_EQ(bad.out, "");
  Result nothing = Ctl(With({"params", "set"}));
  EXPECT_EQ(nothing.code, 2);
  EXPECT_THAT(nothing.err, HasSubstr("--alpha"));
}

TEST_F(AiboctlTest, Snapshot) {
  Result r = Ctl(With({"-o", "json", "snapshot"}));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(json::parse(r.out)["snapshot_id"].is_number());
}

// Episodes and export print what the server answers; dreaming outside offline
// mode is refused (exit 1 with the server's message), and in offline mode over
// a store with no episodes it is a clear no-op.
TEST_F(AiboctlTest, EpisodesExportAndDreaming) {
  Result episodes = Ctl(With({"-o", "json", "episodes", "list"}));
  ASSERT_EQ(episodes.code, 0) << episodes.err;
  const json listed = json::parse(episodes.out, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(listed.is_discarded()) << episodes.out;

  auto control = aibo::v1::Control::NewStub(daemon_.channel());
  grpc::ClientContext ectx;
  aibo::v1::ExportRequest ereq;
  ereq.set_format("jsonl");
  auto reader = control->Export(&ectx, ereq);
  aibo::v1::ExportChunk chunk;
  std::string direct;
  while (reader->Read(&chunk)) direct += chunk.data();
  ASSERT_TRUE(reader->Finish().ok());
  Result ex = Ctl(With({"export", "--format", "jsonl"}));
  ASSERT_EQ(ex.code, 0) << ex.err;
  EXPECT_EQ(ex.out, direct);

  Result refused = Ctl(With({"dream", "start"}));
  EXPECT_EQ(refused.code, 1);
  EXPECT_THAT(refused.err, HasSubstr("offline"));
  EXPECT_EQ(refused.out, "");
  Result cancel = Ctl(With({"-o", "json", "dream", "cancel"}));
  ASSERT_EQ(cancel.code, 0) << cancel.err;
  EXPECT_EQ(json::parse(cancel.out)["cancelled"], false);

  ASSERT_EQ(Ctl(With({"mode", "set", "offline"})).code, 0);
  Result empty = Ctl(With({"dream", "start", "--sweeps", "5", "--rbf", "on"}));
  ASSERT_EQ(empty.code, 0) << empty.err;
  EXPECT_THAT(empty.out, HasSubstr("empty"));
  EXPECT_THAT(empty.out, HasSubstr("nothing to dream over"));
  Result usage = Ctl(With({"dream", "start", "--rbf", "maybe"}));
  EXPECT_EQ(usage.code, 2);
}

TEST(AiboctlNoServerTest, NamesTheAddressAndDeadline) {
  Result r = Ctl({"--addr", kNoServer, "--timeout", "2", "status"});
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(kNoServer));
  EXPECT_THAT(r.err, HasSubstr("2 s deadline"));
  EXPECT_THAT(r.err, HasSubstr("--addr"));
  EXPECT_EQ(r.out, "");
  Result stream = Ctl({"--addr", kNoServer, "--timeout", "1", "watch"});
  EXPECT_EQ(stream.code, 1);
  EXPECT_THAT(stream.err, HasSubstr(kNoServer));
  // AIBO_ADDR is the fallback for --addr.
  Result env = Ctl({"--timeout", "1", "mode", "get"}, {{"AIBO_ADDR", kNoServer}});
  EXPECT_EQ(env.code, 1);
  EXPECT_THAT(env.err, HasSubstr(kNoServer));
}

// A Control that answers every GetStatus with `code` and `message`, as aibod
// does while it starts.
class RefusingControl final : public v1::Control::Service {
 public:
  RefusingControl(grpc::StatusCode code, std::string message)
      : code_(code), message_(std::move(message)) {}
  grpc::Status GetStatus(grpc::ServerContext*, const v1::GetStatusRequest*,
                         v1::StatusReply*) override {
    return grpc::Status(code_, message_);
  }

 private:
  grpc::StatusCode code_;
  std::string message_;
};

Result CtlAgainst(RefusingControl* control, const std::vector<std::string>& args) {
  grpc::ServerBuilder builder;
  builder.RegisterService(control);
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  std::vector<std::string> all = {"--addr", "127.0.0.1:" + std::to_string(port)};
  all.insert(all.end(), args.begin(), args.end());
  Result r = Ctl(all);
  server->Shutdown();
  return r;
}

TEST(AiboctlStartingServerTest, SaysAibodIsStartingNotThatItCannotBeReached) {
  RefusingControl starting(grpc::StatusCode::UNAVAILABLE,
                           "aibod is starting: recovering the store (5 of 10 records)");
  Result r = CtlAgainst(&starting, {"--timeout", "5", "status"});
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("is still starting"));
  EXPECT_THAT(r.err, HasSubstr("recovering the store (5 of 10 records)"));
  EXPECT_THAT(r.err, HasSubstr("aiboctl health"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("Is aibod running there?")));

  RefusingControl handing_over(grpc::StatusCode::CANCELLED, "CANCELLED");
  Result c = CtlAgainst(&handing_over, {"--timeout", "5", "status"});
  EXPECT_EQ(c.code, 1);
  EXPECT_THAT(c.err, HasSubstr("cancelled the call (CANCELLED: CANCELLED)"));
  EXPECT_THAT(c.err, HasSubstr("Try again."));
}

TEST(AiboctlUsageTest, UsageErrorsExitTwo) {
  for (const std::vector<std::string>& args :
       std::vector<std::vector<std::string>>{{},
                                             {"frobnicate"},
                                             {"--timeout", "-1", "status"},
                                             {"--timeout", "soon", "status"},
                                             {"-o", "yaml", "status"},
                                             {"episodes", "show"},
                                             {"episodes", "show", "seven"},
                                             {"mode"},
                                             {"export", "--format", "xml"},
                                             {"status", "--no-such-flag"}}) {
    Result r = Ctl(args);
    EXPECT_EQ(r.code, 2) << ::testing::PrintToString(args);
    EXPECT_NE(r.err, "") << ::testing::PrintToString(args);
    EXPECT_EQ(r.out, "") << ::testing::PrintToString(args);
  }
  Result missing = Ctl({"--token-file", "/nonexistent/aiboctl-token", "status"});
  EXPECT_EQ(missing.code, 2);
  EXPECT_THAT(missing.err, HasSubstr("--token-file"));
  Result help = Ctl({"--help"});
  EXPECT_EQ(help.code, 0);
  EXPECT_THAT(help.out, HasSubstr("status"));
  EXPECT_EQ(help.err, "");
}

// Problems only seen after parsing (files that cannot be read or written, a
// --state that does not parse, nothing to set) are exit 2 with one line naming
// the subcommand, and nothing on stdout. None of these reaches a server.
TEST(AiboctlUsageTest, ProblemsFoundAfterParsingExitTwoWithTheirMessage) {
  TempDir dir;
  const std::string missing = dir.path() + "/no-such-file";
  const std::string unwritable = dir.path() + "/no-such-dir/out.jsonl";
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"policy", "--state", "Pink_Ball"},
       "aiboctl policy: error: --state: 'Pink_Ball' is not NAME=VALUE; write e.g. "
       "--state Pink_Ball=1,Distance=400\n"},
      {{"why", "--state", "Pink_Ball=1,=3"},
       "aiboctl why: error: --state: '=3' is not NAME=VALUE; write e.g. "
       "--state Pink_Ball=1,Distance=400\n"},
      {{"policy", "--state", "Pink_Ball=1,Distance=far"},
       "aiboctl policy: error: --state: the value of Distance ('far') is not a finite "
       "number\n"},
      {{"--tls", "--ca-file", missing, "status"},
       "aiboctl status: error: cannot read --ca-file '" + missing + "'\n"},
      {{"export", "-f", unwritable},
       "aiboctl export: error: export: cannot write '" + unwritable + "'\n"},
      {{"why", "--ambiguous", "--state", "Distance=400"},
       "aiboctl why: error: why --ambiguous lists every state judged both ways; it "
       "takes no --state or --memory\n"},
      {{"params", "set"},
       "aiboctl params set: error: params set: nothing to set; give at least one of "
       "--alpha, --gamma, --lambda, --beta, --r-rc, --memory-length, --reset-table\n"},
  };
  for (const auto& [args, message] : cases) {
    std::vector<std::string> all = {"--addr", kNoServer, "--timeout", "1"};
    all.insert(all.end(), args.begin(), args.end());
    Result r = Ctl(all);
    EXPECT_EQ(r.code, 2) << ::testing::PrintToString(args);
    EXPECT_EQ(r.err, message);
    EXPECT_EQ(r.out, "") << ::testing::PrintToString(args);
  }
  // The token file's own messages (clients/common/token_file.h) come on the
  // same one line, for the file given and for the one in AIBO_TOKEN_FILE.
  const std::string empty = dir.Write("empty", "# no token here\n\n");
  for (const Result& r :
       {Ctl({"--addr", kNoServer, "--token-file", missing, "status"}),
        Ctl({"--addr", kNoServer, "mode", "get"}, {{"AIBO_TOKEN_FILE", missing}})}) {
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, ::testing::MatchesRegex(
                           "aiboctl (status|mode get): error: cannot read token file '" +
                           missing + "'; [^\n]*--token-file[^\n]*\n"));
    EXPECT_EQ(r.out, "");
  }
  Result no_token = Ctl({"--addr", kNoServer, "--token-file", empty, "status"});
  EXPECT_EQ(no_token.code, 2);
  EXPECT_THAT(no_token.err, ::testing::StartsWith("aiboctl status: error: token file '" +
                                                  empty + "' holds no token"));
  EXPECT_EQ(no_token.out, "");
}

class AiboctlTokenTest : public ::testing::Test {
 protected:
  AiboctlTokenTest()
      : server_tokens_(dir_.Write("tokens",
                                  "viewer view-token-0123456789abcdef\n"
                                  "operator op-token-0123456789abcdef\n")),
        daemon_(WithTokens(server_tokens_)) {}
  static DaemonOptions WithTokens(const std::string& path) {
    DaemonOptions o;
    o.extra_args = {"--token-file", path};
    return o;
  }
  TempDir dir_;
  std::string server_tokens_;
  Daemon daemon_;
};

TEST_F(AiboctlTokenTest, WrongTokenSaysWhatToDo) {
  ASSERT_TRUE(daemon_.ok());
  const std::string wrong = dir_.Write("wrong", "wrong-token-0123456789abcdef\n");
  Result r = Ctl({"--addr", daemon_.address(), "--token-file", wrong, "status"});
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("UNAUTHENTICATED"));
  EXPECT_THAT(r.err, HasSubstr("--token-file"));
  Result none = Ctl({"--addr", daemon_.address(), "status"});
  EXPECT_EQ(none.code, 1);
  EXPECT_THAT(none.err, HasSubstr("AIBO_TOKEN_FILE"));
}

TEST_F(AiboctlTokenTest, RolesAndEnvFallback) {
  ASSERT_TRUE(daemon_.ok());
  const std::string viewer =
      dir_.Write("viewer", "# mine\nview-token-0123456789abcdef\n");
  const std::string op = dir_.Write("op", "operator op-token-0123456789abcdef\n");
  Result get = Ctl({"mode", "get"},
                   {{"AIBO_ADDR", daemon_.address()}, {"AIBO_TOKEN_FILE", viewer}});
  EXPECT_EQ(get.code, 0) << get.err;
  Result denied =
      Ctl({"--addr", daemon_.address(), "--token-file", viewer, "mode", "set", "teach"});
  EXPECT_EQ(denied.code, 1);
  EXPECT_THAT(denied.err, HasSubstr("PERMISSION_DENIED"));
  EXPECT_THAT(denied.err, HasSubstr("operator"));
  Result allowed = Ctl({"--addr", daemon_.address(), "mode", "set", "teach"},
                       {{"AIBO_TOKEN_FILE", op}});
  EXPECT_EQ(allowed.code, 0) << allowed.err;
}

TEST_F(AiboctlTest, WatchTailsEvents) {
  std::atomic<bool> done{false};
  Result r;
  std::thread watcher([&] {
    r = Ctl(With({"-o", "json", "watch", "--count", "1", "--for", "30"}));
    done = true;
  });
  // The subscription starts at some point; keep causing events until it has one.
  const std::vector<std::string> modes = {"teach", "idle"};
  for (int i = 0; !done && i < 600; ++i) {
    Ctl(With({"mode", "set", modes[i % 2]}));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  watcher.join();
  ASSERT_EQ(r.code, 0) << r.err;
  json j = json::parse(r.out);
  EXPECT_TRUE(j.contains("mode")) << r.out;
}

TEST_F(AiboctlTest, BinarySeparatesStdoutStderrAndExitCodes) {
  TempDir dir;
  Result ok =
      RunBinary({"--addr", daemon_.address(), "-o", "json", "status"}, dir.path());
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_TRUE(json::parse(ok.out).contains("mode"));
  EXPECT_EQ(ok.err, "");

  Result usage = RunBinary({"mode", "set", "flying"}, dir.path());
  EXPECT_EQ(usage.code, 2);
  EXPECT_EQ(usage.out, "");
  EXPECT_THAT(usage.err, HasSubstr("flying"));

  Result down = RunBinary({"--addr", kNoServer, "--timeout", "1", "status"}, dir.path());
  EXPECT_EQ(down.code, 1);
  EXPECT_EQ(down.out, "");
  EXPECT_THAT(down.err, HasSubstr(kNoServer));

  Result completion = RunBinary({"completion", "bash"}, dir.path());
  EXPECT_EQ(completion.code, 0);
  EXPECT_THAT(completion.out, HasSubstr("complete -F _aiboctl aiboctl"));
  EXPECT_EQ(completion.out, BashCompletion());
}

TEST(AiboctlCompletionTest, CoversSubcommandsAndIsCommitted) {
  const std::string script = BashCompletion();
  EXPECT_THAT(script,
              HasSubstr("\"mode set\") words=\"idle teach online combined offline"));
  EXPECT_THAT(script, HasSubstr("\"dream\") words=\"start cancel watch"));
  EXPECT_THAT(script, HasSubstr("--token-file"));
  // Every option that takes a file completes file names, the mTLS pair too.
  EXPECT_THAT(script, HasSubstr("--token-file|--ca-file|--cert|--key|-f|--file) "
                                "COMPREPLY=($(compgen -f"));
  EXPECT_EQ(ReadFile(std::string(AIBO_SOURCE_DIR) + "/deploy/aiboctl.bash-completion"),
            script)
      << "regenerate: aiboctl completion bash > deploy/aiboctl.bash-completion";
}

// aiboctl over a Unix socket, alone: an in-process gRPC server serves the
// standard health service on unix: in a temporary directory, and the real
// binary checks it (aibod's own socket is tests/integration/listeners_test.cc).
TEST(AiboctlUnixSocketTest, ChecksHealthOverASocketByAddressAndWithNoAddress) {
  TempDir dir;
  const std::string path = dir.path() + "/aibod.sock";
  // The default health service is served only beside a synchronous service.
  static v1::Control::Service control;
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  builder.RegisterService(&control);
  builder.AddListeningPort("unix:" + path, grpc::InsecureServerCredentials());
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  ASSERT_NE(server, nullptr);
  for (const std::string& addr : {"unix:" + path, "unix://" + path}) {
    Result r = RunBinary({"--addr", addr, "health"}, dir.path());
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(r.out, "SERVING\n");
  }
  // No address: the socket $AIBO_SOCKET names.
  const std::vector<std::string> env = {"AIBO_SOCKET=" + path,
                                        "AIBO_CLIENTS_CONFIG=" + dir.path() + "/none"};
  Result r = RunBinary({"health"}, dir.path(), env);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "SERVING\n");
  server->Shutdown();
}

// Contexts end to end with the real binary and XDG_CONFIG_HOME in a temporary
// directory: flags > environment > context > defaults; config view and
// use-context; an unknown context or a wrong key is exit 2.
TEST_F(AiboctlTest, ContextsGiveWayToTheEnvironmentAndToFlags) {
  TempDir dir;
  const std::string cfg = dir.path() + "/cfg/aibo-learn";
  std::filesystem::create_directories(cfg);
  const std::string file = cfg + "/clients.toml";
  dir.Write("cfg/aibo-learn/secret.token", "s3cr3t-token-value\n");
  std::ofstream(file)
      << "# where aibod is\ncurrent_context = \"down\"\n\n[contexts.down]\n"
         "addr = \""
      << kNoServer << "\"\n\n[contexts.up]\naddr = \"" << daemon_.address()
      << "\"\ntoken_file = \"secret.token\"\n";
  const std::vector<std::string> env = {"XDG_CONFIG_HOME=" + dir.path() + "/cfg"};
  const auto plus = [&env](const std::string& var) {
    std::vector<std::string> e = env;
    e.push_back(var);
    return e;
  };
  // The current context over the default address.
  Result r = RunBinary({"--timeout", "1", "status"}, dir.path(), env);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(kNoServer));
  // --context and AIBO_CONTEXT over current_context.
  r = RunBinary({"--context", "up", "status"}, dir.path(), env);
  EXPECT_EQ(r.code, 0) << r.err;
  r = RunBinary({"status"}, dir.path(), plus("AIBO_CONTEXT=up"));
  EXPECT_EQ(r.code, 0) << r.err;
  // The environment over the context, the flag over both.
  r = RunBinary({"status"}, dir.path(), plus("AIBO_ADDR=" + daemon_.address()));
  EXPECT_EQ(r.code, 0) << r.err;
  r = RunBinary({"--addr", daemon_.address(), "status"}, dir.path(),
                plus(std::string("AIBO_ADDR=") + kNoServer));
  EXPECT_EQ(r.code, 0) << r.err;
  r = RunBinary({"--timeout", "1", "--context", "up", "status"}, dir.path(),
                plus(std::string("AIBO_ADDR=") + kNoServer));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(kNoServer));

  r = RunBinary({"--context", "office", "status"}, dir.path(), env);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("office"));
  EXPECT_THAT(r.err, HasSubstr(file));

  r = RunBinary({"config", "view"}, dir.path(), env);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("current context: down"));
  EXPECT_THAT(r.out, HasSubstr("* down addr=" + std::string(kNoServer)));
  EXPECT_THAT(r.out, HasSubstr("  up addr=" + daemon_.address()));
  EXPECT_THAT(r.out, HasSubstr("token_file=" + cfg + "/secret.token"));
  EXPECT_THAT(r.out, Not(HasSubstr("s3cr3t")));

  r = RunBinary({"config", "use-context", "up"}, dir.path(), env);
  EXPECT_EQ(r.code, 0) << r.err;
  r = RunBinary({"status"}, dir.path(), env);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(ReadFile(file), HasSubstr("# where aibod is\ncurrent_context = \"up\"\n"));
  r = RunBinary({"config", "use-context", "office"}, dir.path(), env);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("no context office"));

  // use-context on no file makes one, private.
  const std::vector<std::string> fresh = {"XDG_CONFIG_HOME=" + dir.path() + "/fresh"};
  r = RunBinary({"config", "use-context", "lab"}, dir.path(), fresh);
  EXPECT_EQ(r.code, 0) << r.err;
  struct stat st {};
  ASSERT_EQ(stat((dir.path() + "/fresh/aibo-learn/clients.toml").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);

  std::ofstream(file) << "[contexts.up]\nadr = \"x:1\"\n";
  r = RunBinary({"status"}, dir.path(), env);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr(file + ":2: contexts.up.adr: unknown key"));
}

}  // namespace
}  // namespace aibo::aiboctl
