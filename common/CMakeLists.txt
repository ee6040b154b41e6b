# Header-only vocabulary shared by every module: Status, StatusOr.
add_library(aibo_common INTERFACE)
target_include_directories(aibo_common INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_features(aibo_common INTERFACE cxx_std_20)
