# What every client of aibod shares: the channel factory (addresses, TLS,
# tokens), the connection flags and clients.toml, and the channel a
# long-lived client keeps (the bridge, the dashboard and the joystick).
find_package(gRPC CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
add_library(aibo_client_common STATIC
  address.cc
  aibod_channel.cc
  clients_config.cc
  connection.cc
  connection_flags.cc
  resolve_connection.cc
  tls_files.cc
  token_file.cc
)
aibo_module_headers(aibo_client_common clients/common)
target_link_libraries(aibo_client_common
  PUBLIC aibo_common gRPC::grpc++ CLI11::CLI11
  PRIVATE aibo_quote aibo_tls_pair OpenSSL::Crypto PkgConfig::TOMLPP)
target_compile_options(aibo_client_common PRIVATE ${AIBO_WARNINGS})
