# aibo-joy: the mapping, the pad interpreter and the key decoder as units; the
# pad loop driven through SDL's virtual joystick, and the binary on a pty,
# against the real aibod (daemon_harness) with a stand-in robot on RobotLink.
find_package(gRPC CONFIG REQUIRED)
find_package(SDL2 REQUIRED)
aibo_add_test_binary(joy_test
  SOURCES joy_mapping_test.cc pad_interpreter_test.cc keyboard_input_test.cc
          joy_e2e_test.cc
  LIBS aibo_daemon_harness aibo_joy aibo_joy_mapping aibo_client_common aibo_proto aibo_child_process gRPC::grpc++
       SDL2::SDL2)
target_compile_definitions(joy_test PRIVATE
  AIBOD_BIN="$<TARGET_FILE:aibod>"
  AIBO_JOY_BIN="$<TARGET_FILE:aibo-joy>"
  AIBO_JOY_DEFAULT_TOML="${PROJECT_SOURCE_DIR}/deploy/joy-default.toml")
add_dependencies(joy_test aibod aibo-joy)
