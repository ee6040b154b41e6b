# libFuzzer targets, one per parser of bytes from outside (fuzz/README.md).
# Built only with AIBO_BUILD_FUZZERS, which instruments every library; each
# target links libFuzzer's main. `aibo-fuzzers` builds them all.
add_custom_target(aibo-fuzzers)

# aibo_fuzzer(<name> LIBS <libraries...>): <name>_fuzzer from <name>_fuzzer.cc.
function(aibo_fuzzer name)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  add_executable(${name}_fuzzer ${name}_fuzzer.cc)
  target_link_libraries(${name}_fuzzer PRIVATE ${F_LIBS})
  target_link_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
  target_compile_options(${name}_fuzzer PRIVATE ${AIBO_WARNINGS})
  aibo_module_headers(${name}_fuzzer fuzz)
  add_dependencies(aibo-fuzzers ${name}_fuzzer)
endfunction()

find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

aibo_fuzzer(rcode_reader LIBS aibo_rcode)
aibo_fuzzer(rcode_reply LIBS aibo_rcode)
aibo_fuzzer(sim_interpreter LIBS aibo_sim aibo_rcode)
aibo_fuzzer(daemon_config LIBS aibo_daemon_config)
aibo_fuzzer(scenario LIBS aibo_scenario)
aibo_fuzzer(record_payload LIBS aibo_storage)
aibo_fuzzer(jsonl_import LIBS aibo_storage)
aibo_fuzzer(dash_http LIBS aibo_dash_http)
