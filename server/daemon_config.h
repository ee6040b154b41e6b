// DaemonConfig: everything aibod is started with, read from a TOML file
// (deploy/aibod.toml documents every field) and overridden by flags.
//
// Plain values; the functions are pure and thread-safe.
#ifndef AIBO_SERVER_DAEMON_CONFIG_H_
#define AIBO_SERVER_DAEMON_CONFIG_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "learning/dreamer.h"
#include "learning/learner_config.h"
#include "learning/learner_profile.h"

namespace aibo::server {

struct SecurityConfig {
  std::string tls_cert;       // PEM server certificate chain
  std::string tls_key;        // PEM private key
  std::string tls_client_ca;  // PEM; when set, clients must present a cert it signed
  std::string token_file;     // "<role> <token>" lines; not world-readable
};

// [limits]: what one peer may hold (deploy/aibod.toml documents each key).
// Restart to change.
struct LimitsConfig {
  int stream_queue_messages = 256;      // unread replies per RobotLink/Teleop stream
  int stream_queue_bytes = 1 << 20;     // their serialized bytes
  int event_queue_bytes = 1 << 20;      // per Events subscriber (event_queue counts)
  int max_frame_bytes = 64 * 1024;      // one RobotLink message
  int max_streams_per_peer = 64;        // RobotLink, Teleop, Events per client address
  int max_streams = 512;                // in total
  int keepalive_time_ms = 5000;         // ping a connection silent this long
  int keepalive_timeout_ms = 5000;      // and close it when the ping goes unanswered
  int max_connection_idle_ms = 600000;  // close a connection without calls
  int handshake_timeout_ms = 10000;     // a connection must speak HTTP/2 (TLS) by then
  // A connection whose descriptor comes within this many of RLIMIT_NOFILE is
  // closed at accept (gRPC, the socket, /metrics), so a flood of connections
  // leaves descriptors for the store and the clients already in; 0: only
  // when accept itself fails (EMFILE).
  int descriptor_reserve = 32;
  // Viewers' store reads (episodes, ambiguities, exports) run on this many
  // threads, one kept free of exports, with at most store_reader_queue
  // waiting; past that a read is refused with RESOURCE_EXHAUSTED.
  int store_reader_threads = 3;
  int store_reader_queue = 64;
};

struct DaemonConfig {
  std::string listen = "127.0.0.1:50051";  // TCP; empty: none
  // The Unix socket for clients on this machine ("unix:/path"); empty: none.
  // Unset: LocalSocketOf's default. Trusted by its file permissions: a call
  // there without a token gets `local_role`.
  std::optional<std::string> local_socket;
  std::string local_socket_mode = "0660";  // octal
  std::string local_socket_group;          // empty: this process's group
  std::string local_role = "operator";
  std::string port_file;  // when set, the bound port is written here once listening
  std::string state_dir = "/var/lib/aibod";
  std::string log_level = "info";
  std::string mode = "idle";                      // the mode at start-up
  std::string metrics_listen = "127.0.0.1:9464";  // empty: no /metrics
  // /metrics has no authentication: a metrics_listen that is not loopback is
  // refused unless this says the metrics may be public.
  bool metrics_public = false;
  std::string metrics_port_file;
  int lease_timeout_ms = 500;
  int action_timeout_ms = 5000;
  int event_queue = 1024;  // per subscriber
  int max_message_bytes = 1 << 20;
  uint64_t seed = 1;
  uint64_t snapshot_every = 50000;  // log records between automatic snapshots
  // Caps the store's database file at this many pages (SQLite pages, 4 KiB
  // each); appends beyond it are refused with RESOURCE_EXHAUSTED. 0: no cap.
  uint64_t store_max_pages = 0;
  std::vector<int> praise_voice_ids;
  std::vector<int> scold_voice_ids;
  bool touch_feedback = true;
  // A touch of the same sensor within this long of the last one is the same
  // touch held (the bridge reports a held flag in every frame): one praise or
  // scolding per press, not one per frame. 0: every report counts.
  int touch_debounce_ms = 500;
  // Praise or scolding this soon after the robot ended an episode itself, and
  // before the episode begun since has completed a step, judges that ending
  // (Learner::JudgeEnding), not the running episode; 0: never.
  int ending_feedback_ms = 1500;
  SecurityConfig security;
  LimitsConfig limits;
  // --salvage only (no config key, so a file cannot leave it on): recovery
  // skips log records that do not decode or name what the learner lacks, and
  // store_health counts them, instead of refusing to start (DATA_LOSS).
  bool salvage = false;
  // [learner] profile: which learning parameters are fixed (learner_profile.h).
  // Applied to `learner` and `dreaming` by ParseDaemonConfig.
  learning::LearnerProfile learner_profile = learning::LearnerProfile::kRecommended;
  learning::LearnerConfig learner;
  // [dreaming]: the defaults of a dream (Control.StartDreaming overrides them);
  // the filter, progress and cancel fields are not configured here.
  learning::DreamOptions dreaming;
};

// `local_socket` in effect: as set, or by default
// "unix:$RUNTIME_DIRECTORY/aibod.sock" when RUNTIME_DIRECTORY is set (systemd's
// RuntimeDirectory=aibod makes it /run/aibod), else "unix:<state_dir>/aibod.sock"
// ("" without a state_dir).
std::string LocalSocketOf(const DaemonConfig& config);

// local_socket_mode as a mode (0..0777); INVALID_ARGUMENT quoting it.
StatusOr<unsigned> LocalSocketMode(const std::string& text);

// The defaults: the recommended profile over the thesis's behaviour-sequence
// task (Pink_Ball, all 24 actions, memory 3).
DaemonConfig DefaultDaemonConfig();

// Reads TOML over `base`; fields absent from the text keep their value.
// INVALID_ARGUMENT naming the field ("learner.sensors[2].edges: ...").
Status ParseDaemonConfig(std::string_view toml_text, DaemonConfig* config);
Status LoadDaemonConfigFile(const std::string& path, DaemonConfig* config);
// OK, or INVALID_ARGUMENT naming the first bad field (including the learner's).
Status ValidateDaemonConfig(const DaemonConfig& config);

// The effective config as TOML that ParseDaemonConfig reads back.
std::string DaemonConfigToToml(const DaemonConfig& config);

// Which live-safe fields differ between a and b (for SIGHUP's log line).
std::vector<std::string> LiveChanges(const DaemonConfig& a, const DaemonConfig& b);
// The fields SIGHUP cannot change that differ (they need a restart).
std::vector<std::string> RestartChanges(const DaemonConfig& a, const DaemonConfig& b);

}  // namespace aibo::server

#endif  // AIBO_SERVER_DAEMON_CONFIG_H_
