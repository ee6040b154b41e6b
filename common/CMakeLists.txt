# Header-only vocabulary shared by every module: Status, StatusOr, the RNG, and
# (aibo_grpc_status) the one Status <-> grpc::Status conversion.
add_library(aibo_common INTERFACE)
aibo_module_headers(aibo_common common)
target_compile_features(aibo_common INTERFACE cxx_std_20)

find_package(gRPC CONFIG REQUIRED)
add_library(aibo_grpc_status INTERFACE)
target_link_libraries(aibo_grpc_status INTERFACE aibo_common gRPC::grpc++)

# The one way the teacher, the tests and the benchmarks start child programs.
add_library(aibo_child_process STATIC child_process.cc)
target_link_libraries(aibo_child_process PUBLIC aibo_common)
target_compile_options(aibo_child_process PRIVATE ${AIBO_WARNINGS})

# The one way a process quotes what a peer sent (errors, logs).
add_library(aibo_quote STATIC quote.cc)
target_link_libraries(aibo_quote PUBLIC aibo_common)
target_compile_options(aibo_quote PRIVATE ${AIBO_WARNINGS})

# The descriptor an accept loop keeps in reserve for running out (EMFILE);
# the guarded acceptor below uses it.
add_library(aibo_spare_descriptor STATIC spare_descriptor.cc)
target_link_libraries(aibo_spare_descriptor PUBLIC aibo_common)
target_compile_options(aibo_spare_descriptor PRIVATE ${AIBO_WARNINGS})

# Heap tuning for long-running daemons (glibc's arenas and malloc_trim).
add_library(aibo_heap STATIC heap.cc)
target_link_libraries(aibo_heap PUBLIC aibo_common)
target_compile_options(aibo_heap PRIVATE ${AIBO_WARNINGS})

# The one way a TOML config file refuses an unknown key (aibo-sim, rcode-bridge).
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
add_library(aibo_toml_keys STATIC toml_keys.cc)
target_link_libraries(aibo_toml_keys PUBLIC aibo_common PkgConfig::TOMLPP PRIVATE aibo_quote)
target_compile_options(aibo_toml_keys PRIVATE ${AIBO_WARNINGS})

# The one accept loop (TCP and Unix sockets) that survives running out of
# descriptors: aibod's listeners, /metrics, aibo-dash and aibo-sim use it.
find_package(Boost 1.74 REQUIRED)
find_package(spdlog REQUIRED)
add_library(aibo_guarded_acceptor STATIC guarded_acceptor.cc)
target_link_libraries(aibo_guarded_acceptor
  PUBLIC aibo_common aibo_spare_descriptor Boost::headers
  PRIVATE spdlog::spdlog)
target_compile_options(aibo_guarded_acceptor PRIVATE ${AIBO_WARNINGS})

# A TLS certificate and its key checked before gRPC gets them (aibod, clients).
find_package(OpenSSL REQUIRED)
add_library(aibo_tls_pair STATIC tls_pair.cc)
target_link_libraries(aibo_tls_pair PUBLIC aibo_common PRIVATE OpenSSL::Crypto)
target_compile_options(aibo_tls_pair PRIVATE ${AIBO_WARNINGS})
