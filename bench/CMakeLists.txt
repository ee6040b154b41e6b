# Benchmarks: built with the project, never run by ctest. Module benchmarks that
# need their module's libraries are defined in that module's CMakeLists.txt.
add_executable(learning_bench learning_bench.cc)
target_link_libraries(learning_bench PRIVATE aibo_learning)
target_compile_options(learning_bench PRIVATE ${AIBO_WARNINGS})

add_executable(dream_bench dream_bench.cc)
target_link_libraries(dream_bench PRIVATE aibo_learning)
target_compile_options(dream_bench PRIVATE ${AIBO_WARNINGS})
