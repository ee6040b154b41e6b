# Command-line and other clients of aibod; each links aibo_proto only.
add_subdirectory(aiboctl)
