#include "server/daemon.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/generic/async_generic_service.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <pthread.h>
#include <signal.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <future>
#include <thread>

#ifdef AIBO_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

#include "common/startup.h"
#include "common/stop_signals.h"
#include "server/brain.h"
#include "server/detail/finished.h"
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

// `listen` with its port replaced by `port` ("0.0.0.0:0" -> "0.0.0.0:4711").
std::string WithPort(const std::string& listen, int port) {
  const size_t colon = listen.rfind(':');
  if (colon == std::string::npos) return listen;
  return listen.substr(0, colon + 1) + std::to_string(port);
}

// What every server aibod starts shares.
struct ServerSetup {
  std::shared_ptr<grpc::ServerCredentials> creds;
  int max_message_bytes = 0;
  LimitsConfig limits;
};

// A server on `address` with `services` (or the start-up service); sets
// *port to the bound port, 0 when it could not listen. Health starts
// NOT_SERVING. SO_REUSEPORT lets the running server bind the start-up
// server's port before that one closes, so the port never goes dark.
//
// Every connection is pinged once silent for limits.keepalive_time_ms and
// closed when the ping goes unanswered for keepalive_timeout_ms: a frozen
// peer (a stopped process, a dead network) cannot hold the robot link or the
// lease for the minutes TCP takes to notice. A connection that has not
// finished its HTTP/2 (TLS) handshake by handshake_timeout_ms, or has had no
// call for max_connection_idle_ms, is closed too.
std::unique_ptr<grpc::Server> StartServer(
    const std::string& address, const ServerSetup& setup,
    const std::vector<std::unique_ptr<grpc::Service>>& services,
    grpc::CallbackGenericService* generic, int* port) {
  grpc::ServerBuilder builder;
  *port = 0;
  builder.AddListeningPort(address, setup.creds, port);
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 1);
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
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || *port == 0) {
    *port = 0;
    return nullptr;
  }
  server->GetHealthCheckService()->SetServingStatus(false);
  return server;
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
  if (Status s = CheckListenPolicy(config.listen, tls, auth.enabled()); !s.ok()) {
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
  StartupProgress progress;
  StartingService starting_service(&progress);
  std::unique_ptr<grpc::Server> starting;
  int port = 0;
  auto write_port_file = [&] {
    if (config.port_file.empty()) return;
    if (Status s = WriteFileAtomically(config.port_file, std::to_string(port) + "\n");
        !s.ok()) {
      spdlog::error("port_file: {}", s.ToString());
    }
  };
  auto fail_start = [&](int code) {
    if (starting != nullptr) {
      starting->Shutdown(std::chrono::system_clock::now() +
                         std::chrono::milliseconds(200));
      if (!config.port_file.empty()) {
        std::error_code ec;
        std::filesystem::remove(config.port_file, ec);
      }
    }
    return code;
  };

  boost::asio::io_context io(1);
  auto work = boost::asio::make_work_guard(io);
  Metrics metrics;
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
    starting = StartServer(config.listen, setup, {}, &starting_service, &port);
    if (starting == nullptr) {
      spdlog::critical("cannot listen on {}", config.listen);
      (void)making.get();
      return 1;
    }
    spdlog::info("aibod listening on {} (port {}), {}; starting", config.listen, port,
                 tls ? "TLS" : "plaintext");
    write_port_file();
  }
  StatusOr<std::unique_ptr<Brain>> made = making.get();
  if (!made.ok()) {
    spdlog::critical("refusing to start: {}", made.status().ToString());
    return fail_start(2);
  }
  std::unique_ptr<Brain> brain = std::move(*made);
  std::thread brain_thread([&io] { io.run(); });

  // The running server binds the start-up server's port beside it (or the
  // configured address); then the start-up server closes, its clients
  // reconnect to this one, and health turns SERVING.
  ServiceDeps deps{brain.get(), &hub, &auth, &metrics, config.limits};
  std::vector<std::unique_ptr<grpc::Service>> services = MakeServices(deps);
  const std::string address =
      starting != nullptr ? WithPort(config.listen, port) : config.listen;
  int bound = 0;
  std::unique_ptr<grpc::Server> server =
      StartServer(address, setup, services, nullptr, &bound);
  if (starting != nullptr) {
    starting->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(200));
    starting.reset();
    if (server == nullptr) {
      // No SO_REUSEPORT (e.g. a unix socket): bind once the port is free.
      server = StartServer(address, setup, services, nullptr, &bound);
    }
  }
  if (server == nullptr || (port != 0 && bound != port)) {
    spdlog::critical("cannot listen on {}", address);
    if (server != nullptr) server->Shutdown();
    if (port != 0 && !config.port_file.empty()) {
      std::error_code ec;
      std::filesystem::remove(config.port_file, ec);
    }
    work.reset();
    io.stop();
    brain_thread.join();
    return 1;
  }
  // A quick start writes the port file once it serves, as before.
  const bool port_file_due = port == 0;
  if (port_file_due) {
    port = bound;
    spdlog::info("aibod listening on {} (port {}), {}", config.listen, port,
                 tls ? "TLS" : "plaintext");
  }
  grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService();

  detail::MetricsHttpServer metrics_http(
      [&metrics] { return metrics.RenderPrometheus(); });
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
  spdlog::info("aibod serving on {} (port {})", config.listen, port);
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
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(500));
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
  server.reset();
  work.reset();
  io.stop();
  brain_thread.join();
  spdlog::info("aibod stopped");
  return 0;
}

}  // namespace aibo::server
