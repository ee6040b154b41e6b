# aiboctl against the real aibod on loopback, in-process and as a process.
find_package(gRPC CONFIG REQUIRED)
aibo_add_test_binary(aiboctl_test
  SOURCES aiboctl_test.cc
  LIBS aibo_aiboctl aibo_daemon_harness aibo_proto aibo_child_process gRPC::grpc++)
target_compile_definitions(aiboctl_test PRIVATE
  AIBOD_BIN="$<TARGET_FILE:aibod>" AIBOCTL_BIN="$<TARGET_FILE:aiboctl>"
  AIBO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(aiboctl_test aibod aiboctl)
