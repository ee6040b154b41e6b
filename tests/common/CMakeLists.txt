aibo_add_test_binary(common_test
  SOURCES grpc_status_test.cc mutex_test.cc inbox_test.cc child_process_test.cc quote_test.cc
           rate_limiter_test.cc heap_test.cc toml_keys_test.cc guarded_acceptor_test.cc
  LIBS aibo_grpc_status aibo_child_process aibo_quote aibo_heap aibo_toml_keys
       aibo_guarded_acceptor Threads::Threads)
