cmake_minimum_required(VERSION 3.25)
project(aibo_learn VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The install layout (bin, /etc with prefix /usr, share); cmake/aibo_package.cmake.
include(GNUInstallDirs)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

option(AIBO_BUILD_TESTS "Build the GoogleTest suites" ON)
option(AIBO_BUILD_BENCH "Build the benchmarks under bench/" ON)
# libFuzzer targets under fuzz/ (clang only; deploy/fuzz.sh builds them in
# build-fuzz/). Every library is instrumented for the fuzzer and built with
# ASan and UBSan, so build them in a tree of their own.
option(AIBO_BUILD_FUZZERS "Build the libFuzzer targets under fuzz/" OFF)
if(AIBO_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "AIBO_BUILD_FUZZERS needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  # UBSan must stop the run, or libFuzzer would report nothing.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined
                      -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings apply to our own targets only (generated protobuf code is exempt).
set(AIBO_WARNINGS -Wall -Wextra -Wpedantic)

find_package(Threads REQUIRED)
include(cmake/aibo_module.cmake)

add_subdirectory(common)
add_subdirectory(learning)
# Modules are added as they exist, in dependency order. AIBO_SKIP_MODULES leaves
# some out (e.g. to build the learning core alone).
set(AIBO_SKIP_MODULES "" CACHE STRING "Top-level modules not to build")
foreach(module proto clients/common storage server rcode_bridge clients)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${module}/CMakeLists.txt AND NOT module IN_LIST AIBO_SKIP_MODULES)
    add_subdirectory(${module})
  endif()
endforeach()

if(AIBO_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
if(AIBO_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(AIBO_BUILD_BENCH)
  add_subdirectory(bench)
endif()
add_subdirectory(experiments)
# Configs, units, completion and docs, and the Debian package (deploy/package.sh).
include(cmake/aibo_package.cmake)
