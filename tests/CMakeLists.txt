# One GoogleTest binary per module; each folder mirrors a source folder.
function(aibo_add_test_binary name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${AIBO_WARNINGS})
  aibo_module_headers(${name} tests)
  # Labelled with the binary's name, so a stage can pick binaries (ctest -L).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${name})
endfunction()

foreach(dir common learning storage server rcode_bridge clients integration experiments docs
    deploy)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt AND NOT dir IN_LIST AIBO_SKIP_MODULES)
    add_subdirectory(${dir})
  endif()
endforeach()
