# The experience log (SQLite, the source of truth), Q-table snapshots, recovery
# and re-derivation, export and import.
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)

add_library(aibo_storage
  config_codec.cc
  dream_episodes.cc
  judged_steps.cc
  detail/file_checks.cc
  detail/lock_file.cc
  detail/reads.cc
  detail/schema.cc
  detail/sqlite.cc
  detail/writer.cc
  export.cc
  log_record.cc
  log_writer.cc
  record_payload.cc
  recorder.cc
  replay.cc
  sqlite_store.cc
)
target_link_libraries(aibo_storage
  PUBLIC aibo_learning aibo_common aibo_quote
  PRIVATE SQLite::SQLite3 nlohmann_json::nlohmann_json Threads::Threads)
aibo_module_headers(aibo_storage storage)
target_compile_options(aibo_storage PRIVATE ${AIBO_WARNINGS})

if(AIBO_BUILD_BENCH)
  # The storage tests' synthetic world (tests/storage/world.h), header only,
  # so the benchmark measures the records the tests check.
  add_library(aibo_storage_test_world INTERFACE)
  target_link_libraries(aibo_storage_test_world INTERFACE aibo_storage)
  aibo_module_headers(aibo_storage_test_world tests/storage)

  add_executable(storage_bench ${PROJECT_SOURCE_DIR}/bench/storage_bench.cc)
  target_link_libraries(storage_bench PRIVATE aibo_storage aibo_storage_test_world
                        SQLite::SQLite3)
  target_compile_options(storage_bench PRIVATE ${AIBO_WARNINGS})
endif()
