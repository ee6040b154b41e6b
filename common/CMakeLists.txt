# Header-only vocabulary shared by every module: Status, StatusOr, the RNG, and
# (aibo_grpc_status) the one Status <-> grpc::Status conversion.
add_library(aibo_common INTERFACE)
aibo_module_headers(aibo_common common)
target_compile_features(aibo_common INTERFACE cxx_std_20)

find_package(gRPC CONFIG REQUIRED)
add_library(aibo_grpc_status INTERFACE)
target_link_libraries(aibo_grpc_status INTERFACE aibo_common gRPC::grpc++)
