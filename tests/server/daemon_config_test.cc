#include "server/daemon_config.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <functional>

namespace aibo::server {
namespace {

TEST(ServerDaemonConfigTest, TheDeployExampleParsesAndValidates) {
  DaemonConfig c = DefaultDaemonConfig();
  Status s = LoadDaemonConfigFile(AIBO_DEPLOY_CONFIG, &c);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_TRUE(ValidateDaemonConfig(c).ok()) << ValidateDaemonConfig(c).ToString();
  EXPECT_EQ(c.learner.sensors.size(), 5u);
  EXPECT_EQ(c.learner.actions.size(), 24);
  EXPECT_EQ(c.learner.reward.final_key, learning::FinalKey::kTransition);
  EXPECT_TRUE(c.learner.reward.resolve_by_evidence);
  EXPECT_TRUE(c.learner.reward.skip_revisited_finals);
  EXPECT_EQ(c.learner.reward.rc_key, learning::FinalKey::kTransition);
  EXPECT_EQ(c.learner.fill_unvisited,
            (std::vector<std::string>{"Pink_Ball_D", "Pink_Ball_H", "Distance"}));
  ASSERT_TRUE(c.learner.sensors[1].mask.has_value());
  EXPECT_EQ(c.learner.sensors[1].mask->gate, "Pink_Ball");
  EXPECT_EQ(c.learner.sensors[4].discretizer.radix(), 4);
  EXPECT_EQ(c.learner.sensors[3].discretizer.kind(),
            learning::Discretizer::Kind::kValueMap);
}

TEST(ServerDaemonConfigTest, PrintedConfigReadsBackTheSame) {
  DaemonConfig c = DefaultDaemonConfig();
  ASSERT_TRUE(LoadDaemonConfigFile(AIBO_DEPLOY_CONFIG, &c).ok());
  c.lease_timeout_ms = 321;
  c.ending_feedback_ms = 2500;
  c.touch_debounce_ms = 750;
  c.metrics_listen = "0.0.0.0:9464";
  c.metrics_public = true;
  c.learner.fill_unvisited = {"Pink_Ball_D", "Distance"};
  c.limits.stream_queue_messages = 17;
  c.limits.store_reader_threads = 5;
  c.limits.store_reader_queue = 9;
  const std::string text = DaemonConfigToToml(c);
  DaemonConfig back = DefaultDaemonConfig();
  Status s = ParseDaemonConfig(text, &back);
  ASSERT_TRUE(s.ok()) << s.ToString() << "\n" << text;
  EXPECT_EQ(DaemonConfigToToml(back), text);
  EXPECT_EQ(back.lease_timeout_ms, 321);
  EXPECT_EQ(back.ending_feedback_ms, 2500);
  EXPECT_EQ(back.touch_debounce_ms, 750);
  EXPECT_TRUE(back.metrics_public);
  EXPECT_EQ(back.limits.stream_queue_messages, 17);
  EXPECT_EQ(back.limits.store_reader_threads, 5);
  EXPECT_EQ(back.limits.store_reader_queue, 9);
  EXPECT_TRUE(ValidateDaemonConfig(back).ok()) << ValidateDaemonConfig(back).ToString();
  EXPECT_EQ(back.learner.fill_unvisited, c.learner.fill_unvisited);
  EXPECT_TRUE(LiveChanges(c, back).empty());
  EXPECT_TRUE(RestartChanges(c, back).empty());
  back.learner.fill_unvisited.pop_back();
  EXPECT_EQ(RestartChanges(c, back), std::vector<std::string>{"learner.fill_unvisited"});
}

// Found by fuzz/daemon_config_fuzzer: a string holding a control character
// was printed raw, and TOML refuses that, so --print-config's output did not
// read back.
TEST(ServerDaemonConfigTest, PrintedStringsWithControlCharactersReadBack) {
  DaemonConfig c = DefaultDaemonConfig();
  c.port_file = std::string(
      "a\rb"
      "\x01"
      "c\\d\"e"
      "\x7f");
  const std::string text = DaemonConfigToToml(c);
  DaemonConfig back = DefaultDaemonConfig();
  Status s = ParseDaemonConfig(text, &back);
  ASSERT_TRUE(s.ok()) << s.ToString() << "\n" << text;
  EXPECT_EQ(back.port_file, c.port_file);
}

TEST(ServerDaemonConfigTest, BadFieldsAreNamed) {
  struct Case {
    const char* toml;
    const char* field;
  };
  const Case cases[] = {
      {"[learner]\nprofile = \"custom\"\nalpha = 1.5\n", "alpha"},
      {"[learner]\nprofile = \"custom\"\nbeta = -1.0\n", "beta"},
      {"[learner]\nmemory_length = 11\n", "memory_length"},
      {"[learner]\nprofile = \"custom\"\nfinal_key = \"maybe\"\n", "final_key"},
      {"[learner]\nprofile = \"custom\"\nfinal_value = \"median\"\n", "final_value"},
      {"[learner]\nprofile = \"custom\"\nfinal_prior = \"one\"\n", "final_prior"},
      {"[learner]\nactions = [\"fly\"]\n", "learner.actions"},
      {"[learner]\nprofile = \"mine\"\n", "learner.profile"},
      {"[learner]\nbeta = 18\n", "learner.beta is fixed by profile \"recommended\""},
      {"[learner]\nprofile = \"thesis\"\nfinal_key = \"transition\"\n",
       "learner.final_key is fixed by profile \"thesis\""},
      {"[learner]\nprofile = \"custom\"\nconfirm_finals = -1\n", "confirm_finals"},
      {"[learner]\nfeedback_delay_ms = [200]\n",
       "learner.feedback_delay_ms: expected [min, max] in milliseconds, got 1 numbers"},
      {"[learner]\nfeedback_delay_ms = [900, 300]\n", "feedback_delay_ms must satisfy"},
      {"[learner]\nprofile = \"thesis\"\nfeedback_delay_ms = [0, 0]\n",
       "learner.feedback_delay_ms is fixed by profile \"thesis\""},
      {"[dreaming]\nrbf = true\n", "dreaming.rbf is fixed by [learner] profile"},
      {"[learner]\nfill_unvisited = \"Pink_Ball\"\n", "learner.fill_unvisited"},
      {"[learner]\nfill_unvisited = [1]\n", "learner.fill_unvisited"},
      {"[learner]\nfill_unvisited = [\"Pink_Ball_D\"]\n", "'Pink_Ball_D'"},
      {"[[learner.sensors]]\nname = \"D\"\nkind = \"edges\"\nmin = 0\nmax = 10\nedges = "
       "[5, 3]\n",
       "learner.sensors[0]"},
      {"[[learner.sensors]]\nname = \"D\"\nkind = \"cubic\"\n",
       "learner.sensors[0].kind"},
      // Refused by the state space, which the learner builds at start.
      {"[[learner.sensors]]\nname = \"D\"\nkind = \"integer\"\nmin = 0\nmax = 1\n"
       "[[learner.sensors]]\nname = \"D\"\nkind = \"integer\"\nmin = 0\nmax = 1\n",
       "learner: sensor 'D' is listed twice"},
      {"lease_timeout_ms = 1\n", "lease_timeout_ms"},
      {"ending_feedback_ms = -1\n", "ending_feedback_ms"},
      {"ending_feedback_ms = \"soon\"\n", "ending_feedback_ms"},
      {"log_level = \"loud\"\n", "log_level"},
      {"touch_debounce_ms = -1\n", "touch_debounce_ms"},
      {"metrics_listen = \"0.0.0.0:9464\"\n",
       "metrics_listen: '0.0.0.0:9464' is not a loopback address, and /metrics has no "
       "authentication; set metrics_public = true"},
      {"metrics_listen = \"127.no-such-host.invalid:9464\"\n", "metrics_public = true"},
      {"listen = 5\n", "listen"},
      {"[limits]\nstream_queue_messages = 0\n",
       "limits.stream_queue_messages must be in 1..1048576, got 0"},
      {"[limits]\nstore_reader_threads = 1\n",
       "limits.store_reader_threads must be in 2..64, got 1"},
      {"[limits]\nstream_queue_bytes = \"lots\"\n",
       "limits.stream_queue_bytes: wrong type"},
      {"[limits]\nstream_queue_byte = 4096\n",
       "line 2: unknown key 'limits.stream_queue_byte' (known in [limits]: "
       "stream_queue_messages"},
      // Misspelt keys in every table, named with their line, not left unseen.
      {"listen = \"127.0.0.1:0\"\nlog_levle = \"debug\"\n",
       "line 2: unknown key 'log_levle' (known at the top: listen,"},
      {"[security]\ntoken = \"t\"\n", "line 2: unknown key 'security.token'"},
      {"[learner]\nprofile = \"custom\"\nbeta_x = 3\n",
       "line 3: unknown key 'learner.beta_x'"},
      {"[[learner.sensors]]\nname = \"D\"\nkind = \"integer\"\nmin = 0\nmaximum = 1\n",
       "line 5: unknown key 'learner.sensors[0].maximum'"},
      {"[[learner.sensors]]\nname = \"D\"\nkind = \"integer\"\nmin = 0\nmax = 1\n"
       "mask = { gate = \"D\", gate_bin = 0, preset = 1 }\n",
       "line 6: unknown key 'learner.sensors[0].mask.preset'"},
      {"[dreaming]\nmax_pass = 3\n", "line 2: unknown key 'dreaming.max_pass'"},
      {"[dream]\nmax_passes = 3\n", "line 1: unknown key 'dream'"},
      // Refused, not wrapped to 10 (2^32 + 10).
      {"lease_timeout_ms = 4294967306\n", "lease_timeout_ms: 4294967306 is out of range"},
      {"this is not toml", "config"},
  };
  for (const Case& c : cases) {
    DaemonConfig config = DefaultDaemonConfig();
    Status s = ParseDaemonConfig(c.toml, &config);
    if (s.ok()) s = ValidateDaemonConfig(config);
    EXPECT_FALSE(s.ok()) << c.toml;
    EXPECT_NE(s.message().find(c.field), std::string::npos) << s.ToString();
  }
}

// fill_unvisited over keys too large for 64 bits is refused when the config
// is validated (aibod --print-config), not only when the learner is built.
TEST(ServerDaemonConfigTest, FillingOverHashedKeysIsRefusedByValidation) {
  DaemonConfig c = DefaultDaemonConfig();
  c.learner.sensors.clear();
  for (int i = 0; i < 20; ++i) {
    c.learner.sensors.push_back(
        {"s" + std::to_string(i), *learning::Discretizer::EqualWidth(0, 1, 100), {}});
  }
  c.dreaming.rbf_width.clear();
  c.learner.fill_unvisited = {"s0"};
  Status s = ValidateDaemonConfig(c);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("learner: fill_unvisited needs state keys that fit 64 bits"),
            std::string::npos)
      << s.ToString();
  c.learner.fill_unvisited.clear();
  EXPECT_TRUE(ValidateDaemonConfig(c).ok()) << ValidateDaemonConfig(c).ToString();
}

TEST(ServerDaemonConfigTest, TheRecommendedProfileIsTheDefaultAndFixesTheLearner) {
  // A [learner] that states only its task learns with the recommended values.
  DaemonConfig c = DefaultDaemonConfig();
  Status s = ParseDaemonConfig(R"(
[learner]
memory_length = 2
[[learner.sensors]]
name = "Pink_Ball"
kind = "integer"
min = 0
max = 1
[[learner.sensors]]
name = "Distance"
kind = "log"
min = 100
max = 900
bins = 4
[[learner.sensors]]
name = "Head_Pan"
kind = "integer"
min = -2
max = 2
)",
                               &c);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(c.learner_profile, learning::LearnerProfile::kRecommended);
  EXPECT_EQ(c.learner.memory_length, 2);
  EXPECT_EQ(c.learner.td.alpha, 0.3);
  EXPECT_EQ(c.learner.policy.beta, 50);
  EXPECT_EQ(c.learner.reward.remote_control_reward, 0.2);
  EXPECT_EQ(c.learner.reward.final_key, learning::FinalKey::kTransition);
  EXPECT_EQ(c.learner.reward.confirm_finals, 2);
  EXPECT_FALSE(c.learner.reward.finals_judge_commands);
  EXPECT_TRUE(c.learner.untried_below_taught);
  EXPECT_TRUE(c.learner.reward.count_passages);
  EXPECT_TRUE(c.learner.reward.weigh_by_consistency);
  EXPECT_EQ(c.learner.fill_unvisited,
            (std::vector<std::string>{"Pink_Ball", "Distance", "Head_Pan"}));
  EXPECT_TRUE(c.dreaming.model_replay);
  EXPECT_FALSE(c.dreaming.rbf);
  EXPECT_EQ(c.learner.feedback_delay.min_ms, learning::kPersonDelay.min_ms);
  EXPECT_EQ(c.learner.feedback_delay.max_ms, learning::kPersonDelay.max_ms);
  // The person's delay is theirs to give, under any profile but the thesis's.
  DaemonConfig prompt = DefaultDaemonConfig();
  ASSERT_TRUE(ParseDaemonConfig("[learner]\nfeedback_delay_ms = [0, 0]\n", &prompt).ok());
  EXPECT_FALSE(prompt.learner.feedback_delay.on());
  EXPECT_EQ(RestartChanges(DefaultDaemonConfig(), prompt),
            std::vector<std::string>{"learner.feedback_delay_ms"});
  // The printed config shows the profile's values commented out and reads back.
  const std::string text = DaemonConfigToToml(c);
  EXPECT_NE(text.find("profile = \"recommended\""), std::string::npos) << text;
  EXPECT_NE(text.find("# beta = 50  # the profile's"), std::string::npos) << text;
  EXPECT_NE(text.find("\nfeedback_delay_ms = [200, 2000]\n"), std::string::npos) << text;
  DaemonConfig back = DefaultDaemonConfig();
  ASSERT_TRUE(ParseDaemonConfig(text, &back).ok()) << text;
  EXPECT_EQ(DaemonConfigToToml(back), text);
}

TEST(ServerDaemonConfigTest, TheThesisAndCustomProfilesKeepTheirOwnMeaning) {
  DaemonConfig thesis = DefaultDaemonConfig();
  ASSERT_TRUE(
      ParseDaemonConfig("[learner]\nprofile = \"thesis\"\nbeta = 9\n", &thesis).ok());
  EXPECT_EQ(thesis.learner.reward.final_key, learning::FinalKey::kState);
  EXPECT_EQ(thesis.learner.reward.rc_key, learning::FinalKey::kState);
  EXPECT_FALSE(thesis.learner.reward.resolve_by_evidence);
  EXPECT_EQ(thesis.learner.reward.confirm_finals, 0);
  EXPECT_TRUE(thesis.learner.reward.finals_judge_commands);
  EXPECT_TRUE(thesis.learner.fill_unvisited.empty());
  EXPECT_FALSE(thesis.learner.untried_below_taught);
  EXPECT_FALSE(thesis.learner.reward.count_passages);
  EXPECT_FALSE(thesis.learner.reward.weigh_by_consistency);
  EXPECT_EQ(thesis.learner.policy.beta, 9);                     // given
  EXPECT_EQ(thesis.learner.reward.remote_control_reward, 0.1);  // 5.3's
  EXPECT_FALSE(thesis.dreaming.model_replay);
  EXPECT_FALSE(thesis.learner.feedback_delay.on());
  // custom: what a [learner] meant before profiles existed.
  DaemonConfig custom = DefaultDaemonConfig();
  ASSERT_TRUE(
      ParseDaemonConfig("[learner]\nprofile = \"custom\"\nalpha = 0.4\n", &custom).ok());
  const learning::LearnerConfig built_in;
  EXPECT_EQ(custom.learner.td.alpha, 0.4);
  EXPECT_EQ(custom.learner.policy.beta, 50);
  EXPECT_EQ(custom.learner.reward.remote_control_reward, 0.1);
  EXPECT_EQ(custom.learner.reward.final_key, built_in.reward.final_key);
  EXPECT_EQ(custom.learner.reward.confirm_finals, 0);
  EXPECT_TRUE(custom.learner.reward.finals_judge_commands);
  EXPECT_TRUE(custom.learner.fill_unvisited.empty());
  EXPECT_FALSE(custom.learner.untried_below_taught);
  EXPECT_FALSE(custom.dreaming.model_replay);
  EXPECT_FALSE(custom.learner.feedback_delay.on());
}

TEST(ServerDaemonConfigTest, LiveChangesAreListed) {
  DaemonConfig a = DefaultDaemonConfig();
  DaemonConfig b = a;
  b.log_level = "debug";
  b.learner.policy.beta = 9;
  b.learner.td.alpha = 0.5;
  b.listen = "127.0.0.1:1";
  EXPECT_EQ(LiveChanges(a, b), (std::vector<std::string>{"log_level", "learner.beta"}));
  EXPECT_EQ(RestartChanges(a, b), (std::vector<std::string>{"listen", "learner.alpha"}));
  DaemonConfig limited = a;
  limited.limits.stream_queue_bytes = 4096;
  EXPECT_EQ(RestartChanges(a, limited),
            std::vector<std::string>{"limits.stream_queue_bytes"});
  // The reward model's options are read when the learner is built: a reload
  // says they need a restart rather than dropping them silently.
  DaemonConfig c = a;
  c.learner.reward.rc_key = learning::FinalKey::kState;
  c.learner.reward.final_value = learning::FinalValue::kMean;
  c.learner.reward.final_prior = 2;
  c.learner.reward.confirm_finals = 3;
  c.learner.reward.finals_judge_commands = true;
  c.learner_profile = learning::LearnerProfile::kCustom;
  EXPECT_EQ(
      RestartChanges(a, c),
      (std::vector<std::string>{"learner.rc_key", "learner.final_value",
                                "learner.final_prior", "learner.confirm_finals",
                                "learner.finals_judge_commands", "learner.profile"}));
  EXPECT_TRUE(LiveChanges(a, c).empty());
}

TEST(ServerDaemonConfigTest, TheLocalSocketDefaultsBesideTheStoreOrInTheRuntimeDir) {
  DaemonConfig c = DefaultDaemonConfig();
  unsetenv("RUNTIME_DIRECTORY");
  c.state_dir = "/var/lib/aibod";
  EXPECT_EQ(LocalSocketOf(c), "unix:/var/lib/aibod/aibod.sock");
  setenv("RUNTIME_DIRECTORY", "/run/aibod", 1);
  EXPECT_EQ(LocalSocketOf(c), "unix:/run/aibod/aibod.sock");
  unsetenv("RUNTIME_DIRECTORY");
  c.state_dir = "";
  EXPECT_EQ(LocalSocketOf(c), "");
  c.local_socket = "unix:/tmp/x.sock";
  EXPECT_EQ(LocalSocketOf(c), "unix:/tmp/x.sock");
  EXPECT_EQ(c.local_socket_mode, "0660");
  EXPECT_EQ(c.local_role, "operator");
  ASSERT_TRUE(
      ParseDaemonConfig("local_socket = \"\"\nlocal_socket_mode = \"0600\"\n"
                        "local_socket_group = \"aibod\"\nlocal_role = \"viewer\"\n",
                        &c)
          .ok());
  EXPECT_EQ(LocalSocketOf(c), "");
  EXPECT_EQ(*LocalSocketMode(c.local_socket_mode), 0600u);
  const std::string text = DaemonConfigToToml(c);
  EXPECT_NE(text.find("local_socket = \"\""), std::string::npos) << text;
  EXPECT_NE(text.find("local_socket_group = \"aibod\""), std::string::npos) << text;
  EXPECT_NE(text.find("local_role = \"viewer\""), std::string::npos) << text;
}

TEST(ServerDaemonConfigTest, BadListenersAreNamed) {
  const auto error = [](const std::function<void(DaemonConfig*)>& change) {
    DaemonConfig c = DefaultDaemonConfig();
    change(&c);
    return ValidateDaemonConfig(c).ToString();
  };
  EXPECT_NE(error([](DaemonConfig* c) {
              c->listen = "";
              c->local_socket = "";
            }).find("both off"),
            std::string::npos);
  EXPECT_NE(error([](DaemonConfig* c) {
              c->local_socket_mode = "0999";
            }).find("local_socket_mode"),
            std::string::npos);
  EXPECT_NE(error([](DaemonConfig* c) {
              c->local_socket_mode = "rw-rw----";
            }).find("local_socket_mode"),
            std::string::npos);
  EXPECT_NE(error([](DaemonConfig* c) { c->local_role = "admin"; }).find("local_role"),
            std::string::npos);
  EXPECT_NE(
      error([](DaemonConfig* c) { c->local_socket = "tcp:/x"; }).find("local_socket"),
      std::string::npos);
  EXPECT_NE(
      error([](DaemonConfig* c) { c->listen = "unix:/run/a.sock"; }).find("local_socket"),
      std::string::npos);
  DaemonConfig only_socket = DefaultDaemonConfig();
  only_socket.listen = "";
  EXPECT_TRUE(ValidateDaemonConfig(only_socket).ok());
}

}  // namespace
}  // namespace aibo::server
