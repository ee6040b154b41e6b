#include "server/daemon.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/generic/async_generic_service.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <pthread.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <optional>
#include <thread>

#ifdef AIBO_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

#include "common/startup.h"
#include "common/stop_signals.h"
#include "common/tls_pair.h"
#include "server/brain.h"
#include "server/detail/finished.h"
#include "server/detail/grpc_listener.h"
#include "server/detail/local_socket.h"
#include "server/detail/metrics_http.h"
#include "server/event_hub.h"
#include "server/metrics.h"
#ifdef AIBO_HAVE_STORAGE
#include "server/recorded_driver.h"
#endif
#include "server/security.h"
#include "server/services.h"

namespace aibo::server {
namespace {

void Notify(const char* state) {
#ifdef AIBO_HAVE_SYSTEMD
  sd_notify(0, state);
#else
  (void)state;
#endif
}

StatusOr<std::string> ReadFile(const std::string& field, const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError(field + ": cannot read '" + path + "'");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

Status WriteFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return UnavailableError("cannot write '" + tmp + "'");
    out << text;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return UnavailableError("cannot rename to '" + path + "': " + ec.message());
  return Status::Ok();
}

// Waits for the brain's strand to run `f`.
template <typename F>
void RunOnStrand(Brain* brain, F f) {
  std::promise<void> done;
  brain->Post([&] {
    f();
    done.set_value();
  });
  done.get_future().wait();
}

// How far start-up has come, for the answers of the start-up server. Written
// by the recovering thread, read by gRPC's.
class StartupProgress {
 public:
  void Recovering(uint64_t done, uint64_t total) {
    done_.store(done);
    total_.store(total);
  }
  std::string Message() const {
    const uint64_t total = total_.load();
    const std::string starting(kAibodStarting);
    if (total == 0) return starting + ": opening the store";
    return starting + ": recovering the store (" + std::to_string(done_.load()) + " of " +
           std::to_string(total) + " records)";
  }

 private:
  std::atomic<uint64_t> done_{0};
  std::atomic<uint64_t> total_{0};
};

// While the brain is being built, every call but grpc.health.v1 and reflection
// (which the start-up server registers itself) is answered UNAVAILABLE with the
// progress; clients retry, or wait for health to say SERVING.
class StartingService final : public grpc::CallbackGenericService {
 public:
  explicit StartingService(const StartupProgress* progress) : progress_(progress) {}
  grpc::ServerGenericBidiReactor* CreateReactor(
      grpc::GenericCallbackServerContext*) override {
    return new detail::FinishedBidi<grpc::ByteBuffer, grpc::ByteBuffer>(
        grpc::Status(grpc::StatusCode::UNAVAILABLE, progress_->Message()));
  }

 private:
  const StartupProgress* progress_;
};

// A start-up shorter than this never listens before the brain exists.
constexpr std::chrono::milliseconds kQuickStart{250};

// What every server aibod starts shares.
struct ServerSetup {
  std::shared_ptr<grpc::ServerCredentials> creds;  // of the TCP listener
  int max_message_bytes = 0;
  LimitsConfig limits;
};

// A gRPC server and the acceptors that feed it connections from `listener`.
struct GrpcServer {
  std::unique_ptr<grpc::experimental::ExternalConnectionAcceptor> tcp;
  std::unique_ptr<grpc::experimental::ExternalConnectionAcceptor> local;
  std::unique_ptr<grpc::Server> server;

  detail::GrpcListener::Targets targets() const { return {tcp.get(), local.get()}; }
};

// A server with `services` (or the start-up service) fed by `listener`'s
// sockets: the TCP port with setup.creds, the Unix socket in plaintext (its
// file permissions are its security). Health starts NOT_SERVING. Null server
// when gRPC cannot build it.
//
// Every connection is pinged once silent for limits.keepalive_time_ms and
// closed when the ping goes unanswered for keepalive_timeout_ms: a frozen
// peer (a stopped process, a dead network) cannot hold the robot link or the
// lease for the minutes TCP takes to notice. A connection that has not
// finished its HTTP/2 (TLS) handshake by handshake_timeout_ms, or has had no
// call for max_connection_idle_ms, is closed too.
GrpcServer StartServer(const ServerSetup& setup, const detail::GrpcListener& listener,
                       const std::vector<std::unique_ptr<grpc::Service>>& services,
                       grpc::CallbackGenericService* generic) {
  using Type = grpc::ServerBuilder::experimental_type::ExternalConnectionType;
  grpc::ServerBuilder builder;
  GrpcServer out;
  if (listener.has_tcp()) {
    out.tcp =
        builder.experimental().AddExternalConnectionAcceptor(Type::FROM_FD, setup.creds);
  }
  if (listener.has_local()) {
    out.local = builder.experimental().AddExternalConnectionAcceptor(
        Type::FROM_FD, grpc::InsecureServerCredentials());
  }
  const LimitsConfig& l = setup.limits;
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, l.keepalive_time_ms);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, l.keepalive_timeout_ms);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  // Server pings are not held back by how little data the peer sends.
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS, l.max_connection_idle_ms);
  builder.AddChannelArgument(GRPC_ARG_SERVER_HANDSHAKE_TIMEOUT_MS,
                             l.handshake_timeout_ms);
  builder.SetMaxReceiveMessageSize(setup.max_message_bytes);
  for (const auto& s : services) builder.RegisterService(s.get());
  if (generic != nullptr) builder.RegisterCallbackGenericService(generic);
  out.server = builder.BuildAndStart();
  if (out.server == nullptr) return {};
  out.server->GetHealthCheckService()->SetServingStatus(false);
  return out;
}

// More descriptors before a flood of connections runs them out: the soft
// limit is raised to the hard one (capped: nothing here needs more, and
// select()-era code in libraries may misbehave above it).
void RaiseDescriptorLimit() {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0) return;
  const rlim_t want = std::min<rlim_t>(limit.rlim_max, 1 << 16);
  if (limit.rlim_cur >= want) return;
  const rlim_t was = limit.rlim_cur;
  limit.rlim_cur = want;
  if (setrlimit(RLIMIT_NOFILE, &limit) == 0) {
    spdlog::info("file descriptor limit raised from {} to {}", was, want);
  } else {
    spdlog::warn("file descriptor limit stays at {}: {}", was, std::strerror(errno));
  }
}

// Binds the listeners of `config` (the TCP port, the Unix socket) on
// `listener`; sets *port to the TCP port (0 without one). The exit code on
// failure: 2 for a setting that cannot work, 1 when something else holds
// the address.
std::optional<int> BindListeners(const DaemonConfig& config,
                                 detail::GrpcListener* listener, int* port) {
  auto refuse = [](const Status& s) {
    spdlog::critical("refusing to start: {}", s.ToString());
    return s.code() == StatusCode::kUnavailable ? 1 : 2;
  };
  *port = 0;
  if (!config.listen.empty()) {
    StatusOr<int> bound = listener->ListenTcp(config.listen);
    if (!bound.ok()) return refuse(bound.status());
    *port = *bound;
  }
  const std::string local = LocalSocketOf(config);
  if (local.empty()) return std::nullopt;
  StatusOr<std::string> path = detail::SocketPath(local);
  if (!path.ok()) return refuse(path.status());
  StatusOr<unsigned> mode = LocalSocketMode(config.local_socket_mode);
  if (!mode.ok()) return refuse(mode.status());
  std::optional<gid_t> group;
  if (!config.local_socket_group.empty()) {
    StatusOr<gid_t> gid = detail::GroupId(config.local_socket_group);
    if (!gid.ok()) return refuse(gid.status());
    group = *gid;
  }
  // The default socket lives in the state directory, which a first start
  // has not made yet (the store would make it next).
  const std::filesystem::path dir = std::filesystem::path(*path).parent_path();
  if (!config.state_dir.empty() && dir == std::filesystem::path(config.state_dir)) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
  }
  if (Status s = listener->ListenLocal(*path, static_cast<mode_t>(*mode), group); !s.ok())
    return refuse(s);
  return std::nullopt;
}

// "127.0.0.1:0 (port 4711, TLS)", "unix:/run/aibod/aibod.sock", or both.
std::string Listening(const DaemonConfig& config, int port, bool tls) {
  std::string out;
  if (!config.listen.empty()) {
    out = config.listen + " (port " + std::to_string(port) + ", " +
          (tls ? "TLS" : "plaintext") + ")";
  }
  const std::string local = LocalSocketOf(config);
  if (!local.empty()) out += (out.empty() ? "" : " and ") + local;
  return out;
}

}  // namespace

int RunDaemon(const DaemonConfig& start_config, const std::string& config_path,
              const std::function<void(DaemonConfig*)>& apply_flags) {
  DaemonConfig config = start_config;
  spdlog::set_level(spdlog::level::from_str(config.log_level));

  const bool tls = !config.security.tls_cert.empty();
  TokenAuth auth;
  if (!config.security.token_file.empty()) {
    StatusOr<TokenAuth> loaded = TokenAuth::LoadFile(config.security.token_file);
    if (!loaded.ok()) {
      spdlog::critical("refusing to start: {}", loaded.status().ToString());
      return 2;
    }
    auth = std::move(*loaded);
  }
  // Validated with the config.
  auth.set_local_role(RoleFromName(config.local_role).value_or(Role::kViewer));
  if (Status s = config.listen.empty()
                     ? Status::Ok()
                     : CheckListenPolicy(config.listen, tls, auth.enabled());
      !s.ok()) {
    spdlog::critical("refusing to start: {}", s.ToString());
    return 2;
  }
  std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
  if (tls) {
    grpc::SslServerCredentialsOptions ssl(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
    StatusOr<std::string> cert = ReadFile("security.tls_cert", config.security.tls_cert);
    StatusOr<std::string> key = ReadFile("security.tls_key", config.security.tls_key);
    if (!cert.ok() || !key.ok()) {
      spdlog::critical("refusing to start: {}",
                       (!cert.ok() ? cert.status() : key.status()).ToString());
      return 2;
    }
    if (Status pair =
            CheckTlsPair(*cert, *key,
                         {"security.tls_cert '" + config.security.tls_cert + "'",
                          "security.tls_key '" + config.security.tls_key + "'"});
        !pair.ok()) {
      spdlog::critical("refusing to start: {}", pair.ToString());
      return 2;
    }
    ssl.pem_key_cert_pairs.push_back({*key, *cert});
    if (!config.security.tls_client_ca.empty()) {
      StatusOr<std::string> ca =
          ReadFile("security.tls_client_ca", config.security.tls_client_ca);
      if (!ca.ok()) {
        spdlog::critical("refusing to start: {}", ca.status().ToString());
        return 2;
      }
      ssl.pem_root_certs = *ca;
      ssl.client_certificate_request =
          GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
    }
    creds = grpc::SslServerCredentials(ssl);
  }

  const ServerSetup setup{creds, config.max_message_bytes, config.limits};

  // Signals are taken by sigwait below; block them before any thread starts.
  const sigset_t signals = BlockStopSignals(Hangup::kTake);

  // A start-up that takes a while (recovering a large store) listens first:
  // health says NOT_SERVING and the aibo.v1 services answer UNAVAILABLE until
  // the brain exists. The port file is written once a server listens, so it
  // says the port is bound, not that aibod serves: clients wait for SERVING.
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  RaiseDescriptorLimit();
  Metrics metrics;
  StartupProgress progress;
  StartingService starting_service(&progress);
  // The listeners are bound first, by aibod itself (detail/grpc_listener.h):
  // a second aibod on the port or the socket stops here, naming it, before
  // it opens the store. Connections wait in the backlog until a server
  // takes them.
  detail::GrpcListenerOptions listener_options;
  listener_options.descriptor_reserve = config.limits.descriptor_reserve;
  listener_options.shed_tcp = &metrics.shed_connections_grpc;
  listener_options.shed_local = &metrics.shed_connections_local;
  detail::GrpcListener listener(listener_options);
  int port = 0;
  if (std::optional<int> code = BindListeners(config, &listener, &port)) return *code;
  const std::string listening = Listening(config, port, tls);
  GrpcServer starting;
  bool port_file_written = false;
  auto write_port_file = [&] {
    if (config.port_file.empty()) return;
    if (Status s = WriteFileAtomically(config.port_file, std::to_string(port) + "\n");
        !s.ok()) {
      spdlog::error("port_file: {}", s.ToString());
    }
    port_file_written = true;
  };
  auto remove_port_file = [&] {
    if (!port_file_written) return;
    std::error_code ec;
    std::filesystem::remove(config.port_file, ec);
  };
  auto fail_start = [&](int code) {
    listener.SetTargets({});
    if (starting.server != nullptr) {
      starting.server->Shutdown(std::chrono::system_clock::now() +
                                std::chrono::milliseconds(200));
    }
    remove_port_file();
    return code;
  };

  boost::asio::io_context io(1);
  auto work = boost::asio::make_work_guard(io);
  // Its own fan-out thread: the brain's strand does not wait for subscribers.
  EventHub hub(static_cast<size_t>(config.event_queue),
               static_cast<size_t>(config.limits.event_queue_bytes),
               EventHub::FanOut::kOwnThread);
  metrics.subscribers = [&hub] { return hub.subscribers(); };
  metrics.dropped_events = [&hub] { return hub.dropped_total(); };
  metrics.stalled_subscribers = [&hub] { return hub.stalled_total(); };

  BrainOptions bo;
  bo.learner = config.learner;
  bo.seed = config.seed;
  bo.lease_timeout = std::chrono::milliseconds(config.lease_timeout_ms);
  bo.action_timeout = std::chrono::milliseconds(config.action_timeout_ms);
  bo.praise_voice_ids = config.praise_voice_ids;
  bo.scold_voice_ids = config.scold_voice_ids;
  bo.touch_feedback = config.touch_feedback;
  bo.touch_debounce = std::chrono::milliseconds(config.touch_debounce_ms);
  bo.ending_feedback = std::chrono::milliseconds(config.ending_feedback_ms);
  StatusOr<Mode> initial = ModeFromName(config.mode);
  if (!initial.ok()) {
    spdlog::critical("refusing to start: {}", initial.status().ToString());
    return fail_start(2);
  }
  // Modes where the policy acts need a robot; start idle and let it link first.
  bo.initial_mode = PolicyActs(*initial) ? Mode::kIdle : *initial;
  bo.dreaming = config.dreaming;
  bo.events = &hub;
#ifdef AIBO_HAVE_STORAGE
  if (!config.state_dir.empty()) {
    RecordedDriverOptions ro;
    ro.state_dir = config.state_dir;
    ro.snapshot_every = config.snapshot_every;
    ro.max_pages = config.store_max_pages;
    ro.salvage = config.salvage;
    ro.metrics = &metrics;
    // `progress` outlives the brain, which may recover again (after a failed
    // commit) long after start-up; the start-up server is gone by then.
    ro.recovery_progress = [&progress](uint64_t done, uint64_t total) {
      progress.Recovering(done, total);
    };
    bo.driver_factory = [ro](const learning::LearnerConfig& c,
                             const learning::LearnerOptions& lo) {
      return OpenRecordedDriver(ro, c, lo);
    };
  }
#else
  spdlog::warn("built without the experience store: nothing learnt is kept");
#endif
  bo.metrics = &metrics;
  // Built on its own thread (signals stay blocked there too); a quick start
  // never shows the start-up server, a slow one is answered by it meanwhile.
  std::future<StatusOr<std::unique_ptr<Brain>>> making = std::async(
      std::launch::async, [&io, &bo] { return Brain::Create(io, std::move(bo)); });
  if (making.wait_for(kQuickStart) != std::future_status::ready) {
    starting = StartServer(setup, listener, {}, &starting_service);
    if (starting.server == nullptr) {
      spdlog::critical("cannot start the start-up gRPC server");
      (void)making.get();
      return 1;
    }
    listener.SetTargets(starting.targets());
    spdlog::info("aibod listening on {}; starting", listening);
    write_port_file();
  }
  StatusOr<std::unique_ptr<Brain>> made = making.get();
  if (!made.ok()) {
    spdlog::critical("refusing to start: {}", made.status().ToString());
    return fail_start(2);
  }
  std::unique_ptr<Brain> brain = std::move(*made);
  std::thread brain_thread([&io] { io.run(); });

  // The running server takes the listeners' connections over from the
  // start-up server; then the start-up server closes, its clients reconnect
  // (to the same port or socket, now this server), and health turns SERVING.
  ServiceDeps deps{brain.get(), &hub, &auth, &metrics, config.limits};
  std::vector<std::unique_ptr<grpc::Service>> services = MakeServices(deps);
  GrpcServer server = StartServer(setup, listener, services, nullptr);
  if (server.server == nullptr) {
    spdlog::critical("cannot start the gRPC server");
    fail_start(1);
    work.reset();
    io.stop();
    brain_thread.join();
    return 1;
  }
  listener.SetTargets(server.targets());
  if (starting.server != nullptr) {
    starting.server->Shutdown(std::chrono::system_clock::now() +
                              std::chrono::milliseconds(200));
    starting = {};
  }
  // A quick start writes the port file once it serves, as before.
  const bool port_file_due = !port_file_written;
  if (port_file_due) spdlog::info("aibod listening on {}", listening);
  grpc::HealthCheckServiceInterface* health = server.server->GetHealthCheckService();

  detail::MetricsHttpOptions metrics_options;
  metrics_options.descriptor_reserve = config.limits.descriptor_reserve;
  metrics_options.shed = &metrics.shed_connections_metrics;
  detail::MetricsHttpServer metrics_http(
      [&metrics] { return metrics.RenderPrometheus(); }, metrics_options);
  if (!config.metrics_listen.empty()) {
    StatusOr<int> mport = metrics_http.Start(config.metrics_listen);
    if (!mport.ok()) {
      spdlog::error("{}", mport.status().ToString());
    } else {
      spdlog::info("metrics on {} (port {})", config.metrics_listen, *mport);
      if (!config.metrics_port_file.empty()) {
        (void)WriteFileAtomically(config.metrics_port_file,
                                  std::to_string(*mport) + "\n");
      }
    }
  }

  health->SetServingStatus(true);
  if (port_file_due) write_port_file();
  spdlog::info("aibod serving on {}", listening);
  Notify("READY=1");

  for (;;) {
    int sig = 0;
    if (sigwait(&signals, &sig) != 0) continue;
    if (sig == SIGHUP) {
      if (config_path.empty()) {
        spdlog::info("SIGHUP: no --config file to reload");
        continue;
      }
      DaemonConfig next = DefaultDaemonConfig();
      Status s = LoadDaemonConfigFile(config_path, &next);
      if (s.ok()) {
        apply_flags(&next);
        s = ValidateDaemonConfig(next);
      }
      if (!s.ok()) {
        spdlog::error("SIGHUP: config not reloaded: {}", s.ToString());
        continue;
      }
      const std::vector<std::string> live = LiveChanges(config, next);
      const std::vector<std::string> restart = RestartChanges(config, next);
      spdlog::set_level(spdlog::level::from_str(next.log_level));
      hub.set_capacity(static_cast<size_t>(next.event_queue));
      RunOnStrand(brain.get(), [&] {
        brain->SetTimeouts(std::chrono::milliseconds(next.lease_timeout_ms),
                           std::chrono::milliseconds(next.action_timeout_ms));
        ParamsChange beta;
        beta.beta = next.learner.policy.beta;
        if (Status s = brain->SetParams(beta); !s.ok()) {
          spdlog::error("SIGHUP: learner.beta not applied: {}", s.ToString());
        }
      });
      std::string applied, ignored;
      for (const auto& f : live) applied += (applied.empty() ? "" : ", ") + f;
      for (const auto& f : restart) ignored += (ignored.empty() ? "" : ", ") + f;
      spdlog::info("SIGHUP: applied [{}]; need a restart [{}]", applied, ignored);
      config.log_level = next.log_level;
      config.lease_timeout_ms = next.lease_timeout_ms;
      config.action_timeout_ms = next.action_timeout_ms;
      config.event_queue = next.event_queue;
      config.learner.policy.beta = next.learner.policy.beta;
      continue;
    }
    spdlog::info("signal {}: shutting down", sig);
    break;
  }

  Notify("STOPPING=1");
  health->SetServingStatus(false);
  // Streams are cancelled after the deadline; the brain finishes its step first
  // because every handler runs on its strand.
  listener.SetTargets({});
  server.server->Shutdown(std::chrono::system_clock::now() +
                          std::chrono::milliseconds(500));
  RunOnStrand(brain.get(), [&] {
    brain->Quiesce();
    StatusOr<uint64_t> snap = brain->Snapshot();
    if (snap.ok()) {
      spdlog::info("snapshot {} written", *snap);
    } else {
      spdlog::warn("no snapshot: {}", snap.status().ToString());
    }
  });
  metrics_http.Stop();
  server = {};
  listener.Stop();  // removes the socket file
  work.reset();
  io.stop();
  brain_thread.join();
  spdlog::info("aibod stopped");
  return 0;
}

}  // namespace aibo::server
