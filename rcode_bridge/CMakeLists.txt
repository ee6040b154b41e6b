# rcode_bridge: the R-CODE line protocol (aibo_rcode) and the simulated robot
# that speaks it (aibo_sim, aibo-sim), with its gRPC control service
# (aibo_sim_grpc).
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

# Framing of R-CODE byte streams; no I/O, reusable by the bridge.
add_library(aibo_rcode rcode_reader.cc)
aibo_module_headers(aibo_rcode rcode_bridge)
target_link_libraries(aibo_rcode PUBLIC aibo_common aibo_quote)
target_compile_options(aibo_rcode PRIVATE ${AIBO_WARNINGS})

# The world model, its control API, the R-CODE interpreter and TCP server.
add_library(aibo_sim
  sim/world.cc
  sim/sim_control.cc
  sim/sim_config.cc
  sim/rcode_interpreter.cc
  sim/rcode_server.cc)
aibo_module_headers(aibo_sim rcode_bridge)
target_link_libraries(aibo_sim
  PUBLIC aibo_common aibo_rcode
  PRIVATE aibo_guarded_acceptor aibo_toml_keys Boost::headers Threads::Threads
          spdlog::spdlog PkgConfig::TOMLPP)
target_compile_options(aibo_sim PRIVATE ${AIBO_WARNINGS})

# The robot side of the bridge: the R-CODE client, the action map and the
# reconnect policy. Boost and toml++ stay private.
add_library(aibo_bridge robot_client.cc action_map.cc backoff.cc)
aibo_module_headers(aibo_bridge rcode_bridge)
target_link_libraries(aibo_bridge
  PUBLIC aibo_common aibo_rcode aibo_actions
  PRIVATE Boost::headers Threads::Threads PkgConfig::TOMLPP)
target_compile_options(aibo_bridge PRIVATE ${AIBO_WARNINGS})

# The gRPC SimWorld control service (and its loopback server), kept apart so
# aibo_sim stays free of gRPC. sim_world_service.h includes generated code, so
# aibo_proto is public; sim_world_server.h does not.
if(NOT TARGET aibo_proto)
  message(FATAL_ERROR "rcode_bridge needs the proto module (aibo_proto) for aibo-sim's "
                      "SimWorld service; do not list proto in AIBO_SKIP_MODULES")
endif()
add_library(aibo_sim_grpc sim/sim_world_service.cc sim/sim_world_server.cc)
aibo_module_headers(aibo_sim_grpc rcode_bridge)
target_link_libraries(aibo_sim_grpc PUBLIC aibo_sim aibo_common aibo_proto PRIVATE aibo_grpc_status)
target_compile_options(aibo_sim_grpc PRIVATE ${AIBO_WARNINGS})

add_executable(aibo-sim sim/main.cc)
target_link_libraries(aibo-sim
  PRIVATE aibo_sim aibo_sim_grpc CLI11::CLI11 spdlog::spdlog Threads::Threads)
target_compile_options(aibo-sim PRIVATE ${AIBO_WARNINGS})
install(TARGETS aibo-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(AIBO_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(sim_bench ${PROJECT_SOURCE_DIR}/bench/sim_bench.cc)
  target_link_libraries(sim_bench PRIVATE aibo_sim aibo_rcode Boost::headers Threads::Threads
                                          benchmark::benchmark spdlog::spdlog)
  target_compile_options(sim_bench PRIVATE ${AIBO_WARNINGS})

  # Loop latency through a real rcode-bridge and aibod against the in-process sim.
  add_executable(bridge_bench ${PROJECT_SOURCE_DIR}/bench/bridge_bench.cc)
  target_link_libraries(bridge_bench PRIVATE aibo_sim aibo_proto aibo_bench_process
                        Threads::Threads)
  target_compile_options(bridge_bench PRIVATE ${AIBO_WARNINGS})
  target_compile_definitions(bridge_bench PRIVATE
    AIBOD_BIN="$<TARGET_FILE:aibod>"
    RCODE_BRIDGE_BIN="$<TARGET_FILE:rcode-bridge>"
    ACTIONS_FILE="${PROJECT_SOURCE_DIR}/deploy/actions-ers210.toml"
    AIBOD_CONFIG="${PROJECT_SOURCE_DIR}/deploy/aibod.toml")
  add_dependencies(bridge_bench aibod rcode-bridge)
endif()

# The bridge proper: RobotClient + ActionMap on one side, aibod's RobotLink
# (gRPC client) on the other, and its executable.
find_package(gRPC CONFIG REQUIRED)
# The bridge is a long-lived client of aibod: it keeps the clients' channel
# (clients/common, added before this module).
add_library(aibo_bridge_link bridge.cc bridge_config.cc)
aibo_module_headers(aibo_bridge_link rcode_bridge)
target_link_libraries(aibo_bridge_link
  PUBLIC aibo_bridge aibo_common aibo_proto aibo_client_common
  PRIVATE aibo_toml_keys aibo_quote gRPC::grpc++ spdlog::spdlog Threads::Threads)
target_compile_options(aibo_bridge_link PRIVATE ${AIBO_WARNINGS})

add_executable(rcode-bridge bridge_main.cc)
target_link_libraries(rcode-bridge
  PRIVATE aibo_bridge_link CLI11::CLI11 spdlog::spdlog Threads::Threads)
target_compile_options(rcode-bridge PRIVATE ${AIBO_WARNINGS})
install(TARGETS rcode-bridge RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
