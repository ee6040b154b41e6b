# aibo-dash: the web dashboard (Boost.Beast HTTP + WebSocket, a gRPC client of
# aibod). The page in web/ is built into the binary as byte arrays.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(Boost REQUIRED)

file(GLOB AIBO_DASH_WEB CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/*)
set(AIBO_DASH_ASSETS_CC ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc)
add_custom_command(
  OUTPUT ${AIBO_DASH_ASSETS_CC}
  COMMAND ${CMAKE_COMMAND} -DWEB_DIR=${CMAKE_CURRENT_SOURCE_DIR}/web
          -DOUT=${AIBO_DASH_ASSETS_CC} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${AIBO_DASH_WEB} ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding the dashboard's web assets"
  VERBATIM)

# Request handling apart from sockets (detail/http_handler.h), with the page,
# so the HTTP fuzzer (fuzz/) needs neither gRPC nor a network.
add_library(aibo_dash_http STATIC
  detail/http_handler.cc host_port.cc ${AIBO_DASH_ASSETS_CC})
aibo_module_headers(aibo_dash_http clients/dash)
target_link_libraries(aibo_dash_http
  PUBLIC aibo_common Boost::headers
  PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(aibo_dash_http PRIVATE ${AIBO_WARNINGS})

add_library(aibo_dash STATIC fan_out.cc dash_model.cc dash_server.cc aibod_link.cc)
aibo_module_headers(aibo_dash clients/dash)
target_link_libraries(aibo_dash
  PUBLIC aibo_common aibo_dash_http aibo_client_common
  PRIVATE aibo_grpc_status aibo_guarded_acceptor aibo_proto gRPC::grpc++
          Boost::headers
          nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(aibo_dash PRIVATE ${AIBO_WARNINGS})

add_executable(aibo-dash main.cc)
target_link_libraries(aibo-dash PRIVATE aibo_dash aibo_client_common CLI11::CLI11)
target_compile_options(aibo-dash PRIVATE ${AIBO_WARNINGS})
install(TARGETS aibo-dash RUNTIME DESTINATION bin)

if(AIBO_BUILD_BENCH)
  # Event -> page latency through the real aibod and aibo-dash (bench/).
  add_executable(dash_bench ${PROJECT_SOURCE_DIR}/bench/dash_bench.cc)
  target_link_libraries(dash_bench PRIVATE aibo_proto aibo_bench_process gRPC::grpc++
                        Boost::headers nlohmann_json::nlohmann_json Threads::Threads)
  target_compile_options(dash_bench PRIVATE ${AIBO_WARNINGS})
  target_compile_definitions(dash_bench PRIVATE AIBOD_BIN="$<TARGET_FILE:aibod>"
                             AIBO_DASH_BIN="$<TARGET_FILE:aibo-dash>")
  add_dependencies(dash_bench aibod aibo-dash)
endif()
