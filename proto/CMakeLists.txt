# The wire protocol: aibo.v1 messages and services, generated once into
# aibo_proto (C++ messages + gRPC stubs) that the daemon, bridge and clients link.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)

set(AIBO_PROTOS
  aibo/v1/common.proto
  aibo/v1/robot_link.proto
  aibo/v1/teleop.proto
  aibo/v1/control.proto
  aibo/v1/policy.proto
  aibo/v1/events.proto
  aibo/v1/sim.proto
)

set(AIBO_PROTO_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${AIBO_PROTO_GEN_DIR})
set(AIBO_PROTO_SRCS)
set(AIBO_PROTO_HDRS)
foreach(proto ${AIBO_PROTOS})
  string(REGEX REPLACE "\\.proto$" "" base ${proto})
  set(outs
    ${AIBO_PROTO_GEN_DIR}/${base}.pb.cc ${AIBO_PROTO_GEN_DIR}/${base}.pb.h
    ${AIBO_PROTO_GEN_DIR}/${base}.grpc.pb.cc ${AIBO_PROTO_GEN_DIR}/${base}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND protobuf::protoc
      --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
      --cpp_out=${AIBO_PROTO_GEN_DIR}
      --grpc_out=${AIBO_PROTO_GEN_DIR}
      --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
      ${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto} ${AIBO_PROTOS}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "protoc ${proto}"
    VERBATIM)
  list(APPEND AIBO_PROTO_SRCS ${AIBO_PROTO_GEN_DIR}/${base}.pb.cc
                              ${AIBO_PROTO_GEN_DIR}/${base}.grpc.pb.cc)
endforeach()

add_library(aibo_proto STATIC ${AIBO_PROTO_SRCS})
# Generated code is not ours to make warning-free: no AIBO_WARNINGS, and the
# include directory is SYSTEM so its headers do not warn in our targets either.
target_include_directories(aibo_proto SYSTEM PUBLIC ${AIBO_PROTO_GEN_DIR})
target_link_libraries(aibo_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_compile_features(aibo_proto PUBLIC cxx_std_20)
# Where the .proto sources live, for tests that generate other languages' code.
set(AIBO_PROTO_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "")
