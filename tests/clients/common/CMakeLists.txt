# The clients' shared parts against real parts: gRPC servers on loopback and
# on Unix sockets, TLS files made by openssl, clients.toml files on disk.
find_package(gRPC CONFIG REQUIRED)
aibo_add_test_binary(clients_common_test
  SOURCES aibod_channel_test.cc address_test.cc clients_config_test.cc connection_test.cc
          resolve_connection_test.cc
  LIBS aibo_client_common aibo_daemon_harness aibo_proto gRPC::grpc++)
