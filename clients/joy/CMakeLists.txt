# aibo-joy: joystick (SDL2 GameController) and keyboard teleop for aibod. The
# mapping and the pad interpreter are pure; the input loops and the Teleop
# session are a library so tests drive them in-process; main() is thin.
find_package(CLI11 CONFIG REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(SDL2 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

# The mapping, the pad interpreter and the key decoder: no SDL, no gRPC.
add_library(aibo_joy_mapping STATIC joy_mapping.cc pad_interpreter.cc keyboard_input.cc)
aibo_module_headers(aibo_joy_mapping clients/joy)
target_link_libraries(aibo_joy_mapping PUBLIC aibo_common aibo_actions
                      PRIVATE PkgConfig::TOMLPP)
target_compile_options(aibo_joy_mapping PRIVATE ${AIBO_WARNINGS})

add_library(aibo_joy STATIC joy_app.cc sdl_input.cc teleop_session.cc)
target_link_libraries(aibo_joy
  PUBLIC aibo_joy_mapping aibo_client_common
  PRIVATE aibo_grpc_status aibo_proto gRPC::grpc++ SDL2::SDL2 Threads::Threads)
target_compile_options(aibo_joy PRIVATE ${AIBO_WARNINGS})

add_executable(aibo-joy main.cc)
target_link_libraries(aibo-joy PRIVATE aibo_joy aibo_client_common CLI11::CLI11 Threads::Threads)
target_compile_options(aibo-joy PRIVATE ${AIBO_WARNINGS})
install(TARGETS aibo-joy RUNTIME DESTINATION bin)
