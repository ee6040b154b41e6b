# aiboctl: the command-line client. The command logic is a library so tests can
# run it in-process; the executable is a thin main().
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(gRPC CONFIG REQUIRED)

add_library(aibo_aiboctl STATIC
  aiboctl.cc
  detail/cli.cc
  detail/cmd_ambiguities.cc
  detail/cmd_config.cc
  detail/cmd_dream.cc
  detail/cmd_episodes.cc
  detail/cmd_export.cc
  detail/cmd_params.cc
  detail/cmd_policy.cc
  detail/cmd_rewards.cc
  detail/cmd_status.cc
  detail/cmd_watch.cc
  detail/completion.cc
  detail/output.cc
  detail/session.cc
)
aibo_module_headers(aibo_aiboctl clients/aiboctl)
target_link_libraries(aibo_aiboctl
  PUBLIC aibo_proto
  PRIVATE aibo_client_common aibo_grpc_status CLI11::CLI11 nlohmann_json::nlohmann_json
          gRPC::grpc++)
target_compile_options(aibo_aiboctl PRIVATE ${AIBO_WARNINGS})

add_executable(aiboctl main.cc)
target_link_libraries(aiboctl PRIVATE aibo_aiboctl)
target_compile_options(aiboctl PRIVATE ${AIBO_WARNINGS})
install(TARGETS aiboctl RUNTIME DESTINATION bin)
