# The learning core: state, Q-table, traces, Q(lambda)/SARSA(lambda), policies,
# the reward model, dreaming. No I/O; depends on the standard library only.

# The action catalogue alone (Table 3's ids and names), for clients that need
# only action names (the bridge's action map, the joystick, the teacher).
add_library(aibo_actions actions.cc)
target_link_libraries(aibo_actions PUBLIC aibo_common)
aibo_module_headers(aibo_actions learning)
target_compile_options(aibo_actions PRIVATE ${AIBO_WARNINGS})

add_library(aibo_learning
  ambiguity.cc
  discretizer.cc
  detail/dream_encoding.cc
  detail/dream_kernels.cc
  detail/dream_sweeping.cc
  dreamer.cc
  eligibility_traces.cc
  feedback_delay.cc
  learner_config.cc
  learner_profile.cc
  policy.cc
  preference_learner.cc
  q_table.cc
  reward_model.cc
  state_space.cc
  td_learner.cc
  td_learner_feedback.cc
  td_learner_state.cc
  thesis_settings.cc
)
target_link_libraries(aibo_learning PUBLIC aibo_actions aibo_common)
aibo_module_headers(aibo_learning learning)
target_compile_options(aibo_learning PRIVATE ${AIBO_WARNINGS})
# The per-step loops (softmax, trace updates) are written to vectorize; -O2 in
# GCC 12 does not vectorize them, and the clamp in the softmax's exp only
# if-converts when floating-point traps are not modelled (values are unchanged:
# the core never enables FP exceptions).
if(NOT CMAKE_BUILD_TYPE STREQUAL "Debug")
  target_compile_options(aibo_learning PRIVATE -O3 -fno-trapping-math)
endif()
