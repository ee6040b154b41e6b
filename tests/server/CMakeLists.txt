find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
aibo_add_test_binary(server_test
  SOURCES brain_test.cc daemon_config_test.cc event_hub_test.cc mode_test.cc
          proto_convert_test.cc security_test.cc services_test.cc thesis_scenarios_test.cc
          export_stream_test.cc stream_limiter_test.cc
  LIBS aibo_server PkgConfig::TOMLPP)
target_compile_definitions(server_test PRIVATE
  AIBO_DEPLOY_CONFIG="${PROJECT_SOURCE_DIR}/deploy/aibod.toml"
  AIBO_EXPERIMENTS_DIR="${PROJECT_SOURCE_DIR}/experiments")
