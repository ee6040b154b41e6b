// aibod's rules, from the binary: strict recovery of a damaged log (and
// --salvage), a read-only store, touch debounce, what an error may quote of
// the peer, the listen checks, token files and the export grant.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/child_process.h"
#include "tests/integration/daemon_harness.h"

namespace aibo::testing {
namespace {

namespace v1 = aibo::v1;
using ::testing::HasSubstr;

// How a run of aibod that should refuse to start ended.
struct Exit {
  int code = 0;  // -1001 when it was still running after the deadline
  std::string err;
};

// Runs aibod with `args` until it exits (killing it after 30 s, so a binary
// that starts instead of refusing fails the test rather than hanging it).
Exit RunAibod(const std::vector<std::string>& args) {
  TempDir dir("aibod-rules-run");
  ChildOptions o;
  o.args = args;
  o.stderr_path = dir.Path("stderr");
  StatusOr<std::unique_ptr<ChildProcess>> child = ChildProcess::Start(AIBOD_BIN, o);
  EXPECT_TRUE(child.ok()) << child.status().ToString();
  Exit run;
  if (!child.ok()) return run;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while ((*child)->Running() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const bool exited = !(*child)->Running();
  run.code = exited ? (*child)->Wait() : ((*child)->Stop(), -1001);
  std::ifstream in(dir.Path("stderr"));
  std::stringstream text;
  text << in.rdbuf();
  run.err = text.str();
  return run;
}

// A config file in `dir` that keeps no store, for runs that must not start:
// a binary that did start would otherwise open the default state_dir.
std::string NoStoreConfig(const TempDir& dir, const std::string& more = "") {
  const std::string path = dir.Path("aibod.toml");
  std::ofstream(path) << "state_dir = \"\"\n" << more;
  return path;
}

// A token file of `text` with `mode`, in `dir`.
std::string TokenFile(const TempDir& dir, const std::string& text, mode_t mode) {
  const std::string path = dir.Path("tokens");
  std::ofstream(path) << text;
  chmod(path.c_str(), mode);
  return path;
}

// The robot linked and teach mode on, with a dashboard watching.
struct Teaching {
  explicit Teaching(const Daemon& daemon, const std::string& token = "")
      : control(v1::Control::NewStub(daemon.channel())),
        dash(daemon.channel(), /*skip_frames=*/true),
        robot(daemon.channel(), token) {
    ready =
        dash.Next([](const v1::Event& e) { return e.has_link() && e.link().linked(); })
            .has_value() &&
        SetModeOn(control.get(), "teach", token).ok();
  }
  void Touch(v1::TouchEvent::Sensor sensor) {
    v1::BridgeMessage m;
    m.mutable_touch()->set_sensor(sensor);
    robot.Send(m);
  }
  void Voice(int id) {
    v1::BridgeMessage m;
    m.mutable_voice()->set_voice_id(id);
    robot.Send(m);
  }
  // Praise rewards seen until the voice praise sent last (the harness's
  // praise_voice_ids = [1]) arrives, which arrives after every touch before it.
  int HeadPatsUntilVoice() {
    robot.Frame(1, 600);
    Voice(1);
    int pats = 0;
    while (auto e = dash.Next([](const v1::Event& e) { return e.has_reward(); })) {
      if (e->reward().cause().find("voice 1") != std::string::npos) return pats;
      if (e->reward().cause().find("head pat") != std::string::npos) ++pats;
    }
    ADD_FAILURE() << "the voice praise never arrived";
    return pats;
  }

  std::unique_ptr<v1::Control::Stub> control;
  FakeDashboard dash;
  FakeRobot robot;
  bool ready = false;
};

TEST(DaemonRulesTest, ATouchHeldOverFramesIsOnePraise) {
  DaemonOptions o;
  // Generous, so a loaded machine cannot stretch one hold into two presses.
  o.root_toml = "touch_debounce_ms = 2000\n";
  Daemon daemon(o);
  ASSERT_TRUE(daemon.ok());
  Teaching t(daemon);
  ASSERT_TRUE(t.ready);
  // Held: the bridge reports the flag with every frame.
  for (int i = 0; i < 30; ++i) {
    t.robot.Frame(1, 600);
    t.Touch(v1::TouchEvent::SENSOR_HEAD);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(t.HeadPatsUntilVoice(), 1);
  // Released for longer than the debounce, then pressed again: a second praise.
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  t.robot.Frame(1, 600);
  t.Touch(v1::TouchEvent::SENSOR_HEAD);
  EXPECT_EQ(t.HeadPatsUntilVoice(), 1);
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonRulesTest, ErrorsQuoteAtMost64BytesOfWhatWasSent) {
  Daemon daemon;
  ASSERT_TRUE(daemon.ok());
  Teaching t(daemon);
  ASSERT_TRUE(t.ready);
  const std::string huge(100000, 'x');
  grpc::Status mode = SetModeOn(t.control.get(), huge);
  EXPECT_EQ(mode.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
      << mode.error_message();
  EXPECT_THAT(mode.error_message(), HasSubstr("'" + std::string(64, 'x') + "...'"));
  EXPECT_LT(mode.error_message().size(), 300u);

  v1::BridgeMessage m;
  auto* f = m.mutable_frame();
  f->set_seq(9);
  auto* ball = f->add_values();
  ball->set_name("Pink_Ball");
  // Under limits.max_frame_bytes (64 KiB), so that the learner refuses it
  // and quotes it; a larger frame is refused before it is read.
  ball->set_unparsed(std::string(60000, 'x'));
  auto* d = f->add_values();
  d->set_name("Distance");
  d->set_raw(500);
  t.robot.Send(m);
  auto rejected =
      t.robot.Next([](const v1::RobotCommand& c) { return c.has_rejection(); });
  ASSERT_TRUE(rejected);
  EXPECT_THAT(rejected->rejection().message(), HasSubstr("Pink_Ball"));
  EXPECT_LT(rejected->rejection().message().size(), 300u);
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonRulesTest, ListenAddressesAreParsedNotMatchedAsPrefixes) {
  TempDir dir("aibod-rules");
  Exit run = RunAibod({"--config", NoStoreConfig(dir), "--listen",
                       "127.no-such-host.invalid:0", "--metrics-listen", "off"});
  EXPECT_EQ(run.code, 2) << run.err;
  EXPECT_THAT(run.err, HasSubstr("is not a loopback address"));
}

TEST(DaemonRulesTest, MetricsOnAnotherAddressNeedMetricsPublic) {
  TempDir dir("aibod-rules");
  const std::string config = NoStoreConfig(dir, "metrics_listen = \"0.0.0.0:0\"\n");
  Exit refused = RunAibod({"--config", config, "--print-config"});
  EXPECT_EQ(refused.code, 2) << refused.err;
  EXPECT_THAT(refused.err, HasSubstr("metrics_listen: '0.0.0.0:0' is not a loopback"));
  EXPECT_THAT(refused.err, HasSubstr("metrics_public = true"));
  Exit prefix = RunAibod({"--config", config, "--metrics-listen",
                          "127.no-such-host.invalid:9", "--listen", "127.0.0.1:0"});
  EXPECT_EQ(prefix.code, 2) << prefix.err;
  EXPECT_THAT(prefix.err, HasSubstr("metrics_public"));

  Exit allowed = RunAibod(
      {"--config",
       NoStoreConfig(dir, "metrics_listen = \"0.0.0.0:0\"\nmetrics_public = true\n"),
       "--print-config"});
  EXPECT_EQ(allowed.code, 0) << allowed.err;
}

TEST(DaemonRulesTest, ATokenFileOthersThanItsOwnerMayReadIsRefusedNamingItsMode) {
  TempDir dir("aibod-rules");
  const std::string path = TokenFile(dir, "operator op-token-0123456789abcdef\n", 0640);
  Exit run = RunAibod({"--config", NoStoreConfig(dir), "--listen", "127.0.0.1:0",
                       "--metrics-listen", "off", "--token-file", path});
  EXPECT_EQ(run.code, 2) << run.err;
  EXPECT_THAT(run.err, HasSubstr("'" + path + "' has mode 0640"));
}

TEST(DaemonRulesTest, BearerIsCaseInsensitiveAndExportNeedsTheGrant) {
  TempDir dir("aibod-rules");
  const std::string path = TokenFile(dir,
                                     "viewer view-token-0123456789abcdef\n"
                                     "viewer dash-token-0123456789abcdef export\n"
                                     "operator op-token-0123456789abcdef\n",
                                     0600);
  DaemonOptions o;
  o.extra_args = {"--token-file", path};
  Daemon daemon(o);
  ASSERT_TRUE(daemon.ok());
  auto control = v1::Control::NewStub(daemon.channel());
  auto call = [&](const std::string& authorization, auto method) {
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", authorization);
    return method(&ctx);
  };
  auto status = [&](grpc::ClientContext* ctx) {
    v1::StatusReply reply;
    return control->GetStatus(ctx, {}, &reply);
  };
  EXPECT_TRUE(call("bearer view-token-0123456789abcdef", status).ok());
  EXPECT_TRUE(call("BEARER view-token-0123456789abcdef", status).ok());
  EXPECT_EQ(call("Basic view-token-0123456789abcdef", status).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  auto export_log = [&](grpc::ClientContext* ctx) {
    v1::ExportRequest req;
    req.set_format("jsonl");
    auto reader = control->Export(ctx, req);
    v1::ExportChunk chunk;
    while (reader->Read(&chunk)) {
    }
    return reader->Finish();
  };
  grpc::Status viewer = call("Bearer view-token-0123456789abcdef", export_log);
  EXPECT_EQ(viewer.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_THAT(viewer.error_message(), HasSubstr("export"));
  EXPECT_TRUE(call("Bearer dash-token-0123456789abcdef", export_log).ok());
  EXPECT_TRUE(call("Bearer op-token-0123456789abcdef", export_log).ok());
  EXPECT_EQ(daemon.Stop(), 0);
}

// Runs `sql` on the store in `state` (aibod not running).
void OnStore(const std::string& state, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((state + "/aibod.db").c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK)
      << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

// Teaches one episode into the store in `state` and kills aibod, so no
// snapshot covers the log and the next start replays all of it. The killed
// daemon is kept for its config file (config_path()).
void TeachAndKill(const std::string& state, std::unique_ptr<Daemon>* out) {
  DaemonOptions o;
  o.state_dir = state;
  auto daemon = std::make_unique<Daemon>(o);
  ASSERT_TRUE(daemon->ok());
  {
    Teaching t(*daemon);
    ASSERT_TRUE(t.ready);
    FakeTeleop teleop(daemon->channel());
    ASSERT_TRUE(teleop.Next([](const v1::TeleopUpdate& u) { return u.has_accepted(); }));
    TeachSitDownAndJudge(
        t.robot, teleop,
        [&t] {
          return t.dash
              .Next([](const v1::Event& e) {
                return e.has_state() && !e.state().transition();
              })
              .has_value();
        },
        kWalkForward, 300, /*praise=*/true, 10);
  }
  daemon->Kill();
  *out = std::move(daemon);
}

TEST(DaemonRulesTest, ADamagedLogRecordStopsTheStartAndSalvageSkipsIt) {
  TempDir dir("aibod-rules");
  const std::string state = dir.Path("state");
  std::unique_ptr<Daemon> first;
  ASSERT_NO_FATAL_FAILURE(TeachAndKill(state, &first));
  OnStore(
      state,
      "UPDATE log SET action = -7 WHERE seq = (SELECT MIN(seq) FROM log WHERE kind = 2)");
  Exit refused = RunAibod({"--config", first->config_path(), "--listen", "127.0.0.1:0",
                           "--metrics-listen", "off", "--state-dir", state});
  EXPECT_EQ(refused.code, 2) << refused.err;
  EXPECT_THAT(refused.err, HasSubstr("DATA_LOSS"));
  EXPECT_THAT(refused.err, HasSubstr("(act, episode 1) is damaged: action id -7"));
  EXPECT_THAT(refused.err, HasSubstr("--salvage"));

  DaemonOptions o;
  o.state_dir = state;
  o.extra_args = {"--salvage"};
  Daemon daemon(o);
  ASSERT_TRUE(daemon.ok());
  EXPECT_THAT(StatusOf(v1::Control::NewStub(daemon.channel()).get()).store_health(),
              HasSubstr("salvaged: 1 damaged log records skipped (first: log record"));
  EXPECT_THAT(HttpGet(daemon.metrics_port(), "/metrics"),
              HasSubstr("aibo_store_salvaged_records 1\n"));
  EXPECT_EQ(daemon.Stop(), 0);
}

TEST(DaemonRulesTest, AStoreThatCannotBeWrittenStartsReadOnlyAndIsNotWritten) {
  TempDir dir("aibod-rules");
  const std::string state = dir.Path("state");
  std::unique_ptr<Daemon> first;
  ASSERT_NO_FATAL_FAILURE(TeachAndKill(state, &first));
  {
    DaemonOptions o;  // a clean stop: snapshot written, WAL checkpointed
    o.state_dir = state;
    Daemon daemon(o);
    ASSERT_TRUE(daemon.ok());
    EXPECT_EQ(daemon.Stop(), 0);
  }
  const std::string db = state + "/aibod.db";
  ASSERT_EQ(chmod(db.c_str(), 0444), 0);
  std::ifstream before_in(db, std::ios::binary);
  const std::string before((std::istreambuf_iterator<char>(before_in)), {});
  {
    DaemonOptions o;
    o.state_dir = state;
    Daemon daemon(o);
    ASSERT_TRUE(daemon.ok());
    Teaching t(daemon);
    ASSERT_TRUE(t.ready);
    const v1::StatusReply st = StatusOf(t.control.get());
    EXPECT_THAT(st.store_health(), HasSubstr("read_only: store"));
    EXPECT_THAT(st.store_health(), HasSubstr("is read-only (mode 0444)"));
    EXPECT_GT(st.table_states(), 0u);  // what the store holds is served
    EXPECT_THAT(HttpGet(daemon.metrics_port(), "/metrics"),
                HasSubstr("aibo_store_read_only 1\n"));
    // Nothing new is learnt: a frame is refused, saying why.
    t.robot.Frame(1, 500, 3);
    auto rejected =
        t.robot.Next([](const v1::RobotCommand& c) { return c.has_rejection(); });
    ASSERT_TRUE(rejected);
    EXPECT_EQ(rejected->rejection().code(),
              static_cast<int>(grpc::StatusCode::FAILED_PRECONDITION));
    EXPECT_THAT(rejected->rejection().message(), HasSubstr("read-only"));
    EXPECT_EQ(daemon.Stop(), 0);
  }
  std::ifstream after_in(db, std::ios::binary);
  const std::string after((std::istreambuf_iterator<char>(after_in)), {});
  EXPECT_EQ(after, before);
}

TEST(DaemonRulesTest, AFullStoreIsRetriedAfterABackOffNotOnEveryFrame) {
  TempDir dir("aibod-rules");
  DaemonOptions o;
  o.state_dir = dir.Path("state");
  // The cap never goes below the file's size: "as full as it is now".
  o.extra_args = {"--store-max-pages", "1"};
  Daemon daemon(o);
  ASSERT_TRUE(daemon.ok());
  Teaching t(daemon);
  ASSERT_TRUE(t.ready);
  // A robot at 100 frames/s; each frame observed is a record the full store
  // refuses, and each refusal used to rebuild the learner from the log.
  for (int i = 0; i < 300; ++i) {
    t.robot.Frame(i % 2, 200 + (i * 53) % 600, static_cast<uint64_t>(i + 1));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Frames refused during the back-off say so, with the store's error.
  auto rejected =
      t.robot.Next([](const v1::RobotCommand& c) { return c.has_rejection(); });
  ASSERT_TRUE(rejected);
  EXPECT_EQ(rejected->rejection().code(),
            static_cast<int>(grpc::StatusCode::RESOURCE_EXHAUSTED));
  EXPECT_THAT(rejected->rejection().message(), HasSubstr("tried again in"));
  const std::string metrics = HttpGet(daemon.metrics_port(), "/metrics");
  const std::string sample = "\naibo_store_rebuilds_total ";
  const auto at = metrics.find(sample);
  ASSERT_NE(at, std::string::npos) << metrics;
  const int rebuilds = std::atoi(metrics.c_str() + at + sample.size());
  // Rebuilt once per back-off (250 ms, doubling), not once per frame.
  EXPECT_GE(rebuilds, 1);
  EXPECT_LE(rebuilds, 20);
  EXPECT_THAT(StatusOf(t.control.get()).store_health(), HasSubstr("RESOURCE_EXHAUSTED"));
  EXPECT_EQ(daemon.Stop(), 0);
}

}  // namespace
}  // namespace aibo::testing
