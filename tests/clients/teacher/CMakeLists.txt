# aibo-teacher: scenario parsing, the rule judge, the statistics and writers,
# and a small scenario run end to end on the real processes.
aibo_add_test_binary(teacher_test
  SOURCES condition_test.cc scenario_test.cc judge_test.cc policy_choice_test.cc
          endings_test.cc report_test.cc seed_difference_test.cc compare_test.cc
          runner_test.cc teacher_run_test.cc
  LIBS aibo_teacher aibo_actions aibo_proto aibo_child_process)
target_compile_definitions(teacher_test PRIVATE
  AIBO_TEACHER_BIN="$<TARGET_FILE:aibo-teacher>"
  AIBO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(teacher_test aibo-teacher aibod aibo-sim rcode-bridge)
# experiments/failures, the tally of a kept run's failed evaluations.
add_test(NAME teacher_FailuresTalliesAKeptRun
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/failures_test.sh
          ${PROJECT_SOURCE_DIR}/experiments/failures)
