# What every client of aibod shares: token files, and the channel a long-lived
# client keeps (the bridge, the dashboard and the joystick use it).
find_package(gRPC CONFIG REQUIRED)
add_library(aibo_client_common STATIC token_file.cc aibod_channel.cc)
aibo_module_headers(aibo_client_common clients/common)
target_link_libraries(aibo_client_common PUBLIC aibo_common gRPC::grpc++)
target_compile_options(aibo_client_common PRIVATE ${AIBO_WARNINGS})
