aibo_add_test_binary(learning_test
  SOURCES
    actions_test.cc
    ambiguity_test.cc
    discretizer_test.cc
    state_space_test.cc
    q_table_test.cc
    eligibility_traces_test.cc
    policy_test.cc
    reward_model_test.cc
    td_learner_test.cc
    dreamer_test.cc
    feedback_delay_test.cc
    consistency_test.cc
    final_entries_test.cc
    learner_profile_test.cc
    untried_below_taught_test.cc
  LIBS aibo_learning)
