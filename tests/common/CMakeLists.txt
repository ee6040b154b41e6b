aibo_add_test_binary(common_test
  SOURCES grpc_status_test.cc mutex_test.cc inbox_test.cc child_process_test.cc
  LIBS aibo_grpc_status aibo_child_process Threads::Threads)
