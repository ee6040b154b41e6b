# The clients a person uses; each is a gRPC client of aibod (aibo_proto only).
if(NOT TARGET aibo_client_common)  # rcode_bridge may have added it
  add_subdirectory(common)
endif()
foreach(client aiboctl joy dash teacher)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${client}/CMakeLists.txt)
    add_subdirectory(${client})
  endif()
endforeach()
