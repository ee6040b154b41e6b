find_package(SQLite3 REQUIRED)

add_executable(storage_crash_driver crash_driver.cc)
target_link_libraries(storage_crash_driver PRIVATE aibo_storage)
aibo_module_headers(storage_crash_driver tests)
target_compile_options(storage_crash_driver PRIVATE ${AIBO_WARNINGS})

aibo_add_test_binary(storage_test
  SOURCES config_codec_test.cc store_test.cc crash_test.cc dream_record_test.cc
          judged_steps_test.cc strict_recovery_test.cc
  LIBS aibo_storage aibo_child_process SQLite::SQLite3)
target_compile_definitions(storage_test PRIVATE
  AIBO_CRASH_DRIVER="$<TARGET_FILE:storage_crash_driver>")
add_dependencies(storage_test storage_crash_driver)
