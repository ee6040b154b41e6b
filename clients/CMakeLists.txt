# The clients a person uses; each is a gRPC client of aibod (aibo_proto only).
# clients/common, which the bridge shares, is added by the top level before
# rcode_bridge.
foreach(client aiboctl joy dash teacher)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${client}/CMakeLists.txt)
    add_subdirectory(${client})
  endif()
endforeach()
