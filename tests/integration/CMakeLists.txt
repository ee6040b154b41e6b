# Integration tests: the real aibod, started on a free loopback port.
find_package(gRPC CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)

# The real aibod on a free port, and the stand-in clients that drive it; the
# client and integration tests share it.
add_library(aibo_daemon_harness STATIC daemon_harness.cc pki.cc)
aibo_module_headers(aibo_daemon_harness tests)
target_link_libraries(aibo_daemon_harness
  PUBLIC aibo_actions aibo_proto aibo_child_process gRPC::grpc++ GTest::gtest)
target_compile_definitions(aibo_daemon_harness PRIVATE AIBOD_BIN="$<TARGET_FILE:aibod>")
target_compile_options(aibo_daemon_harness PRIVATE ${AIBO_WARNINGS})
add_dependencies(aibo_daemon_harness aibod)

aibo_add_test_binary(integration_test
  SOURCES integration_test.cc ambiguity_test.cc bridge_e2e_test.cc tls_test.cc
          startup_test.cc store_full_test.cc rules_test.cc store_reads_test.cc
          limits_test.cc listeners_test.cc
  LIBS aibo_daemon_harness aibo_proto gRPC::grpc++ aibo_server aibo_client_common aibo_joy
       aibo_child_process SQLite::SQLite3 OpenSSL::Crypto)
target_compile_definitions(integration_test PRIVATE
  AIBOD_BIN="$<TARGET_FILE:aibod>"
  AIBOCTL_BIN="$<TARGET_FILE:aiboctl>"
  AIBO_SIM_BIN="$<TARGET_FILE:aibo-sim>"
  RCODE_BRIDGE_BIN="$<TARGET_FILE:rcode-bridge>"
  AIBO_ACTIONS_TOML="${PROJECT_SOURCE_DIR}/deploy/actions-ers210.toml")
add_dependencies(integration_test aibod aiboctl aibo-sim rcode-bridge)

# The same daemon through Python's grpcio (Debian's python3-grpcio): health,
# reflection, aibo.v1 calls. The first python3 that can import grpc runs it
# (a pyenv shim on PATH may not have it; Debian's own interpreter does).
find_package(Protobuf REQUIRED)
find_program(AIBO_PATH_PYTHON3 NAMES python3)
find_program(AIBO_SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
set(AIBO_GRPC_PYTHON "")
foreach(candidate ${AIBO_PATH_PYTHON3} ${AIBO_SYSTEM_PYTHON3})
  if(NOT AIBO_GRPC_PYTHON)
    execute_process(COMMAND ${candidate} -c "import grpc, google.protobuf"
                    RESULT_VARIABLE no_grpc OUTPUT_QUIET ERROR_QUIET)
    if(no_grpc EQUAL 0)
      set(AIBO_GRPC_PYTHON ${candidate})
    endif()
  endif()
endforeach()
if(AIBO_GRPC_PYTHON)
  add_test(NAME IntegrationPythonGrpcInterop
    COMMAND ${AIBO_GRPC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_interop_test.py
      --aibod $<TARGET_FILE:aibod>
      --protoc $<TARGET_FILE:protobuf::protoc>
      --proto-dir ${AIBO_PROTO_SOURCE_DIR}
      --std-proto-dir ${CMAKE_CURRENT_SOURCE_DIR}/proto)
  set_tests_properties(IntegrationPythonGrpcInterop PROPERTIES TIMEOUT 120)
else()
  message(WARNING "no python3 with grpcio: IntegrationPythonGrpcInterop not added")
endif()
