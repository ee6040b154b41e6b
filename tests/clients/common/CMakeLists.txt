# The channel long-lived clients keep, against a real gRPC server.
find_package(gRPC CONFIG REQUIRED)
aibo_add_test_binary(clients_common_test
  SOURCES aibod_channel_test.cc
  LIBS aibo_client_common aibo_proto gRPC::grpc++)
