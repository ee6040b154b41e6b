# Benchmarks: built with the project; ctest runs only the soak's smoke test.
# Module benchmarks that need their module's libraries are defined in that
# module's CMakeLists.txt.

# What the benchmarks that start real processes share (bench_process.h).
add_library(aibo_bench_process INTERFACE)
aibo_module_headers(aibo_bench_process bench)
target_link_libraries(aibo_bench_process INTERFACE aibo_child_process)
add_executable(learning_bench learning_bench.cc)
target_link_libraries(learning_bench PRIVATE aibo_learning)
target_compile_options(learning_bench PRIVATE ${AIBO_WARNINGS})

add_executable(dream_bench dream_bench.cc)
target_link_libraries(dream_bench PRIVATE aibo_learning)
target_compile_options(dream_bench PRIVATE ${AIBO_WARNINGS})

# The soak: the real aibod, rcode-bridge and aibo-sim for minutes, with Events
# subscribers, a teleop client and dreams (docs/BENCHMARKS.md).
if(TARGET aibod AND TARGET rcode-bridge AND TARGET aibo-sim)
  find_package(gRPC CONFIG REQUIRED)
  add_executable(soak
    soak/main.cc soak/options.cc soak/soak_common.cc soak/processes.cc
    soak/control.cc soak/latency_probe.cc soak/subscriber.cc
    soak/teleop_person.cc soak/sampler.cc soak/report.cc)
  target_link_libraries(soak PRIVATE aibo_proto aibo_bench_process aibo_actions
                                     gRPC::grpc++ Threads::Threads)
  # tests/rcode_bridge/proc_status.h: how the tests read VmRSS and descriptors.
  aibo_module_headers(soak tests/rcode_bridge)
  target_compile_options(soak PRIVATE ${AIBO_WARNINGS})
  target_compile_definitions(soak PRIVATE
    AIBOD_BIN="$<TARGET_FILE:aibod>"
    RCODE_BRIDGE_BIN="$<TARGET_FILE:rcode-bridge>"
    AIBO_SIM_BIN="$<TARGET_FILE:aibo-sim>"
    ACTIONS_FILE="${PROJECT_SOURCE_DIR}/deploy/actions-ers210.toml"
    AIBOD_CONFIG="${PROJECT_SOURCE_DIR}/deploy/aibod.toml")
  add_dependencies(soak aibod rcode-bridge aibo-sim)
  # Preloaded into the soak to tell aibod's heap from the rest of its memory
  # (soak/heap_sampler.cc).
  add_library(heap_sampler MODULE soak/heap_sampler.cc)
  target_link_libraries(heap_sampler PRIVATE Threads::Threads ${CMAKE_DL_LIBS})
  target_compile_options(heap_sampler PRIVATE ${AIBO_WARNINGS})
  if(AIBO_BUILD_TESTS)
    # The one benchmark ctest runs: 20 s of soak (about 45 s in all), judging
    # only what load cannot blur: no command lost, every dropped event
    # reported, the dreams installed, the processes alive and exiting 0.
    add_test(NAME soak_smoke
             COMMAND soak --minutes 0.34 --idle-s 8 --active-s 10 --sample-s 2
                          --no-timing-targets)
    set_tests_properties(soak_smoke PROPERTIES TIMEOUT 300)
  endif()
endif()
