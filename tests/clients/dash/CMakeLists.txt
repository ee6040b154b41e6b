# aibo-dash: its parts in-process against the real aibod, and the page in a
# real browser (headless Chromium through playwright-core) against real aibod,
# aibo-sim, rcode-bridge and aibo-dash processes.
find_package(gRPC CONFIG REQUIRED)
find_package(Boost REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
aibo_add_test_binary(dash_test
  SOURCES fan_out_test.cc dash_model_test.cc dash_server_test.cc http_handler_test.cc
          dash_flood_test.cc
  LIBS aibo_daemon_harness aibo_dash aibo_proto aibo_child_process gRPC::grpc++ Boost::headers
       nlohmann_json::nlohmann_json)
target_compile_definitions(dash_test PRIVATE
  AIBOD_BIN="$<TARGET_FILE:aibod>" AIBO_DASH_BIN="$<TARGET_FILE:aibo-dash>")
# The browser test runs these too.
add_dependencies(dash_test aibod aibo-dash aibo-sim rcode-bridge aiboctl)

# The browser test. `npm ci` installs the pinned playwright-core into the build
# tree (never the source tree); a missing node, npm or chromium fails the test
# with what to install.
set(AIBO_DASH_NPM_DIR ${CMAKE_CURRENT_BINARY_DIR}/browser)
file(MAKE_DIRECTORY ${AIBO_DASH_NPM_DIR})
configure_file(browser/package.json ${AIBO_DASH_NPM_DIR}/package.json COPYONLY)
configure_file(browser/package-lock.json ${AIBO_DASH_NPM_DIR}/package-lock.json COPYONLY)
find_program(AIBO_NPM npm)
find_program(AIBO_NODE node)
find_program(AIBO_CHROMIUM NAMES chromium chromium-browser)
if(NOT AIBO_CHROMIUM)
  set(AIBO_CHROMIUM /usr/bin/chromium)  # the test says to install it
endif()
if(NOT AIBO_NPM OR NOT AIBO_NODE)
  set(msg "aibo-dash browser test: node and npm are missing; install them with `sudo bash deploy/install-deps.sh` (Debian packages nodejs, npm, chromium), then re-run cmake")
  add_test(NAME DashBrowserNpmCi COMMAND sh -c "echo '${msg}' >&2; exit 1")
  add_test(NAME DashBrowser COMMAND sh -c "echo '${msg}' >&2; exit 1")
else()
  add_test(NAME DashBrowserNpmCi
    COMMAND ${AIBO_NPM} ci --prefix ${AIBO_DASH_NPM_DIR} --no-audit --no-fund
    WORKING_DIRECTORY ${AIBO_DASH_NPM_DIR})
  set_tests_properties(DashBrowserNpmCi PROPERTIES
    FIXTURES_SETUP dash_browser_npm TIMEOUT 300)
  add_test(NAME DashBrowser
    COMMAND ${AIBO_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/dash_browser_test.js
      --modules ${AIBO_DASH_NPM_DIR}/node_modules
      --chromium ${AIBO_CHROMIUM}
      --aibod $<TARGET_FILE:aibod>
      --sim $<TARGET_FILE:aibo-sim>
      --bridge $<TARGET_FILE:rcode-bridge>
      --dash $<TARGET_FILE:aibo-dash>
      --aiboctl $<TARGET_FILE:aiboctl>
      --actions ${PROJECT_SOURCE_DIR}/deploy/actions-ers210.toml
      --config ${PROJECT_SOURCE_DIR}/deploy/aibod.toml
      --out ${CMAKE_CURRENT_BINARY_DIR}/artefacts)
  set_tests_properties(DashBrowser PROPERTIES
    FIXTURES_REQUIRED dash_browser_npm TIMEOUT 300)
endif()
