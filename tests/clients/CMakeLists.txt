# aiboctl against the real aibod on loopback (in-process and as a process), and
# the channel long-lived clients keep, against a real gRPC server.
find_package(gRPC CONFIG REQUIRED)
aibo_add_test_binary(clients_test
  SOURCES aiboctl_test.cc aibod_channel_test.cc ../integration/daemon_harness.cc
  LIBS aibo_aiboctl aibo_client_common aibo_proto aibo_child_process gRPC::grpc++)
target_compile_definitions(clients_test PRIVATE
  AIBOD_BIN="$<TARGET_FILE:aibod>" AIBOCTL_BIN="$<TARGET_FILE:aiboctl>"
  AIBO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(clients_test aibod aiboctl)
