aibo_add_test_binary(common_test
  SOURCES grpc_status_test.cc mutex_test.cc
  LIBS aibo_grpc_status Threads::Threads)
