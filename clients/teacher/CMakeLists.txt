# aibo-teacher: the scripted person who runs the thesis's experiments from
# scenario files. The logic is a library so tests can use it; the executable is
# a thin main(). It starts aibod, aibo-sim and rcode-bridge, found relative to
# itself in the build tree unless given on the command line.
find_package(CLI11 CONFIG REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

# Scenario files and the conditions in them, alone, for the scenario fuzzer
# (fuzz/), which needs no processes or gRPC.
add_library(aibo_scenario STATIC condition.cc scenario.cc)
aibo_module_headers(aibo_scenario clients/teacher)
target_link_libraries(aibo_scenario
  PUBLIC aibo_common PRIVATE aibo_actions aibo_learning PkgConfig::TOMLPP)
target_compile_options(aibo_scenario PRIVATE ${AIBO_WARNINGS})

add_library(aibo_teacher STATIC
  judge.cc policy_choice.cc endings.cc report.cc
  seed_difference.cc compare.cc
  session.cc processes.cc aibod_client.cc world_client.cc scripted_person.cc
  episode_protocol.cc runner.cc)
aibo_module_headers(aibo_teacher clients/teacher)
target_link_libraries(aibo_teacher
  PUBLIC aibo_common aibo_scenario
  PRIVATE aibo_actions aibo_child_process aibo_client_common aibo_grpc_status aibo_learning
          aibo_proto
          gRPC::grpc++ PkgConfig::TOMLPP Threads::Threads)
target_compile_options(aibo_teacher PRIVATE ${AIBO_WARNINGS})

# Paths of the processes it starts, relative to this executable's directory.
file(RELATIVE_PATH aibod_rel ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_BINARY_DIR}/server/aibod)
file(RELATIVE_PATH sim_rel ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_BINARY_DIR}/rcode_bridge/aibo-sim)
file(RELATIVE_PATH bridge_rel ${CMAKE_CURRENT_BINARY_DIR}
     ${CMAKE_BINARY_DIR}/rcode_bridge/rcode-bridge)
file(RELATIVE_PATH actions_rel ${CMAKE_CURRENT_BINARY_DIR}
     ${PROJECT_SOURCE_DIR}/deploy/actions-ers210.toml)

add_executable(aibo-teacher main.cc)
target_link_libraries(aibo-teacher PRIVATE aibo_teacher CLI11::CLI11)
target_compile_options(aibo-teacher PRIVATE ${AIBO_WARNINGS})
target_compile_definitions(aibo-teacher PRIVATE
  AIBO_TEACHER_AIBOD_REL="${aibod_rel}"
  AIBO_TEACHER_SIM_REL="${sim_rel}"
  AIBO_TEACHER_BRIDGE_REL="${bridge_rel}"
  AIBO_TEACHER_ACTIONS_REL="${actions_rel}")
add_dependencies(aibo-teacher aibod aibo-sim rcode-bridge)
install(TARGETS aibo-teacher RUNTIME DESTINATION bin)
