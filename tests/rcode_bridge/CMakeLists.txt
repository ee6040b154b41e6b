find_package(Boost 1.74 REQUIRED)
find_package(gRPC CONFIG REQUIRED)
aibo_add_test_binary(rcode_bridge_test
  SOURCES
    rcode_reader_test.cc
    sim/world_test.cc
    sim/sim_control_test.cc
    sim/rcode_interpreter_test.cc
    sim/rcode_server_test.cc
    sim/sim_config_test.cc
    sim/aibo_sim_process_test.cc
    robot_client_test.cc
    action_map_test.cc
    backoff_test.cc
    sim/sim_world_service_test.cc
    bridge_test.cc
    bridge_process_test.cc
    bridge_config_test.cc
  LIBS aibo_rcode aibo_sim aibo_sim_grpc aibo_proto aibo_bridge aibo_bridge_link aibo_child_process
       gRPC::grpc++
       Boost::headers Threads::Threads)
target_compile_definitions(rcode_bridge_test PRIVATE AIBO_SIM_BIN="$<TARGET_FILE:aibo-sim>"
                                                    RCODE_BRIDGE_BIN="$<TARGET_FILE:rcode-bridge>")
add_dependencies(rcode_bridge_test aibo-sim rcode-bridge)
target_compile_definitions(rcode_bridge_test PRIVATE
  AIBO_ACTIONS_ERS210_TOML="${PROJECT_SOURCE_DIR}/deploy/actions-ers210.toml")
