aibo_add_test_binary(server_test
  SOURCES brain_test.cc daemon_config_test.cc event_hub_test.cc mode_test.cc security_test.cc
    proto_convert_test.cc services_test.cc
  LIBS aibo_server)
target_compile_definitions(server_test PRIVATE
  AIBO_DEPLOY_CONFIG="${PROJECT_SOURCE_DIR}/deploy/aibod.toml")
