# aibo_module_headers(<target> <module>): makes <module>'s headers (a folder of
# the source tree such as `learning` or `clients/common`) visible to <target>
# and to whatever links it, spelled as everywhere in the tree
# ("learning/q_table.h"), and nothing else. The include directory is a folder of
# the build tree that holds one link, <module> -> the source folder, so a target
# that does not link a module cannot include its headers: the build enforces
# the module boundaries. Header-only (INTERFACE) targets export them likewise.
function(aibo_module_headers target module)
  string(REPLACE "/" "_" flat "${module}")
  set(root "${CMAKE_BINARY_DIR}/module_headers/${flat}")
  set(link "${root}/${module}")
  if(NOT IS_SYMLINK "${link}")
    cmake_path(GET link PARENT_PATH parent)
    file(MAKE_DIRECTORY "${parent}")
    file(CREATE_LINK "${PROJECT_SOURCE_DIR}/${module}" "${link}" SYMBOLIC)
  endif()
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(${target} INTERFACE "${root}")
  else()
    target_include_directories(${target} PUBLIC "${root}")
  endif()
endfunction()
