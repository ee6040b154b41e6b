# What every client of aibod shares.
add_library(aibo_client_common STATIC token_file.cc)
target_include_directories(aibo_client_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aibo_client_common PUBLIC aibo_common)
target_compile_options(aibo_client_common PRIVATE ${AIBO_WARNINGS})
