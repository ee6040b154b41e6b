# Benchmarks: built with the project, never run by ctest. Module benchmarks that
# need their module's libraries are defined in that module's CMakeLists.txt.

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
