# aibod: the learner daemon (brain, services, config, security, metrics) as the
# library aibo_server, and the executable around it.
find_package(Boost 1.74 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
pkg_check_modules(SYSTEMD IMPORTED_TARGET libsystemd)
find_package(CLI11 CONFIG QUIET)
find_package(gRPC CONFIG REQUIRED)

# aibod's TOML config on its own, so the config fuzzer (fuzz/) needs neither
# gRPC nor the brain.
# Who may connect and how (tokens, the loopback check): no gRPC, so the
# config's validation and its fuzzer can use it.
add_library(aibo_security security.cc)
target_link_libraries(aibo_security PUBLIC aibo_common PRIVATE aibo_quote)
aibo_module_headers(aibo_security server)
target_compile_options(aibo_security PRIVATE ${AIBO_WARNINGS})

add_library(aibo_daemon_config daemon_config.cc)
target_link_libraries(aibo_daemon_config PUBLIC aibo_learning
                      PRIVATE aibo_quote aibo_security aibo_toml_keys PkgConfig::TOMLPP)
aibo_module_headers(aibo_daemon_config server)
target_compile_options(aibo_daemon_config PRIVATE ${AIBO_WARNINGS})

add_library(aibo_server
  brain.cc
  brain_ambiguity.cc
  brain_dreaming.cc
  brain_feedback.cc
  brain_query.cc
  brain_robot_loop.cc
  brain_teleop.cc
  learner_driver.cc
  daemon.cc
  dream_job.cc
  detail/grpc_listener.cc
  detail/listen_address.cc
  detail/local_socket.cc
  detail/metrics_http.cc
  detail/sensor_values.cc
  detail/stream_limiter.cc
  event_hub.cc
  export_stream.cc
  metrics.cc
  mode.cc
  proto_convert.cc
  services.cc services_robot.cc services_control.cc services_policy.cc
  services_events.cc
  store_reader.cc
)
target_link_libraries(aibo_server
  PUBLIC aibo_daemon_config aibo_learning aibo_proto aibo_quote aibo_security Boost::headers
         spdlog::spdlog aibo_guarded_acceptor
  PRIVATE aibo_grpc_status aibo_heap aibo_tls_pair PkgConfig::TOMLPP gRPC::grpc++_reflection
          Threads::Threads)
aibo_module_headers(aibo_server server)
target_compile_options(aibo_server PRIVATE ${AIBO_WARNINGS})
# The experience store, once the storage module is there.
if(TARGET aibo_storage)
  target_sources(aibo_server PRIVATE recorded_driver.cc)
  target_link_libraries(aibo_server PUBLIC aibo_storage)
  target_compile_definitions(aibo_server PRIVATE AIBO_HAVE_STORAGE=1)
endif()
if(SYSTEMD_FOUND)
  target_link_libraries(aibo_server PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(aibo_server PRIVATE AIBO_HAVE_SYSTEMD=1)
endif()

add_executable(aibod main.cc)
target_link_libraries(aibod PRIVATE aibo_server aibo_heap)
if(TARGET CLI11::CLI11)
  target_link_libraries(aibod PRIVATE CLI11::CLI11)
endif()
target_compile_options(aibod PRIVATE ${AIBO_WARNINGS})
install(TARGETS aibod RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(AIBO_BUILD_BENCH)
  add_executable(daemon_bench ${PROJECT_SOURCE_DIR}/bench/daemon_bench.cc)
  target_link_libraries(daemon_bench PRIVATE aibo_proto aibo_bench_process gRPC::grpc++)
  target_compile_options(daemon_bench PRIVATE ${AIBO_WARNINGS})
  target_compile_definitions(daemon_bench PRIVATE AIBOD_BIN="$<TARGET_FILE:aibod>")
  add_dependencies(daemon_bench aibod)
  # GetStatus latency with and without viewers reading the store.
  add_executable(store_reads_bench ${PROJECT_SOURCE_DIR}/bench/store_reads_bench.cc)
  target_link_libraries(store_reads_bench PRIVATE aibo_proto aibo_bench_process
                        gRPC::grpc++)
  target_compile_options(store_reads_bench PRIVATE ${AIBO_WARNINGS})
  target_compile_definitions(store_reads_bench PRIVATE AIBOD_BIN="$<TARGET_FILE:aibod>")
  add_dependencies(store_reads_bench aibod)
endif()
