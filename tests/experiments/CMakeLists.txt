# The thesis's tabular tasks (experiments/tasks) against the learners.
aibo_add_test_binary(experiments_test
  SOURCES behaviour_sequence_test.cc
  LIBS aibo_tasks aibo_learning)
