# The clients a person uses; each is a gRPC client of aibod (aibo_proto only).
add_subdirectory(common)
foreach(client aiboctl joy dash teacher)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${client}/CMakeLists.txt)
    add_subdirectory(${client})
  endif()
endforeach()
