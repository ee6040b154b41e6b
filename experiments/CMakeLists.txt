# Experiments: tabular tasks from the thesis that run against any Learner, and
# the in-process demo.
add_library(aibo_tasks tasks/behaviour_sequence.cc)
target_link_libraries(aibo_tasks PUBLIC aibo_learning)
aibo_module_headers(aibo_tasks experiments)
target_compile_options(aibo_tasks PRIVATE ${AIBO_WARNINGS})

add_executable(aibo-demo learning_demo.cc)
target_link_libraries(aibo-demo PRIVATE aibo_tasks)
target_compile_options(aibo-demo PRIVATE ${AIBO_WARNINGS})
