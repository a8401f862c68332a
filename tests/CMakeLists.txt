include(GoogleTest)

# One test executable per library; tests/<lib>/*_test.cpp.
function(pm_add_test_suite name dir)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  add_executable(${name} ${sources} ${CMAKE_CURRENT_SOURCE_DIR}/test_meshes.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    PM_TESTDATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/testdata"
    PM_SAMPLE_DIR="${PROJECT_SOURCE_DIR}/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endfunction()

pm_add_test_suite(common_tests common pm_common)
pm_add_test_suite(proto_tests proto pm_proto pm_common)
# alloc_hooks.cpp replaces operator new in the suites that inspect or fail allocations.
target_sources(proto_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/alloc_hooks.cpp)

# --- tools (pmstream-build, pmstream-client) -------------------------------------------------
# tools_tests runs the real executables (paths below) and unit-tests their in-process parts.
pm_add_test_suite(tools_tests tools pm_precompute pm_client_cli pm_proto pm_common)
target_compile_definitions(tools_tests PRIVATE
  PM_BUILD_EXE="$<TARGET_FILE:pmstream-build>"
  PM_CLIENT_EXE="$<TARGET_FILE:pmstream-client>")
add_dependencies(tools_tests pmstream-build pmstream-client)

# --- client mesh library (client/lib): streaming reconstruction, render buffers, geomorphs ----
pm_add_test_suite(client_tests client pm_client pm_proto pm_common)

# --- network client (client/net) ------------------------------------------------------------
# Unit tests, and end-to-end runs against the real server (pm_server, in process on an
# ephemeral loopback port) with the in-process session and the pmstream-client executable.
pm_add_test_suite(client_net_tests client_net pm_client_net pm_server pm_precompute pm_proto
                  pm_common nlohmann_json::nlohmann_json)
target_compile_definitions(client_net_tests PRIVATE PM_CLIENT_EXE="$<TARGET_FILE:pmstream-client>")
add_dependencies(client_net_tests pmstream-client)

# --- streaming server (server/net) ----------------------------------------------------------
# Unit tests, and integration tests over real loopback sockets against the server in process
# (ephemeral port) and the pmstream-server executable (SIGTERM); the nginx test runs when
# nginx is installed and is skipped otherwise.
pm_add_test_suite(server_tests server pm_server pm_precompute pm_proto pm_common
                  nlohmann_json::nlohmann_json)
target_compile_definitions(server_tests PRIVATE
  PM_SERVER_EXE="$<TARGET_FILE:pmstream-server>"
  PM_DOCKER_DIR="${PROJECT_SOURCE_DIR}/docker")
add_dependencies(server_tests pmstream-server)
target_sources(server_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/alloc_hooks.cpp)

# --- reference decoder (scripts/pm_reference.py): PROTOCOL.md conformance -------------------
# An independent Python implementation of proto/PROTOCOL.md, written from the document alone,
# decodes what the real pmstream-build writes and what pmstream-server streams, and must agree
# with pmstream-client (tests/tools/reference_decoder_test.py; docs/reference-decoder.md).
# scripts/setup.sh installs python3, so these tests always run in CI; pm_reference_corpus
# needs PMSTREAM_TEST_MESHES and is reported as skipped without it.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  foreach(case sample partial corrupt corpus stream controls)
    add_test(NAME pm_reference_${case}
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/reference_decoder_test.py
                     ${case}
                     --build $<TARGET_FILE:pmstream-build>
                     --client $<TARGET_FILE:pmstream-client>
                     --server $<TARGET_FILE:pmstream-server>
                     --sample ${PROJECT_SOURCE_DIR}/data/bunny-lowres.ply)
    set_tests_properties(pm_reference_${case} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  endforeach()
  # A web page on another origin reads and streams from real servers in headless Chromium
  # (PROTOCOL.md 6.8: CORS, preflights, Origin checks); skipped without chromium, which
  # scripts/setup.sh installs.
  add_test(NAME pm_browser
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/browser_test.py
                   --build $<TARGET_FILE:pmstream-build>
                   --server $<TARGET_FILE:pmstream-server>
                   --sample ${PROJECT_SOURCE_DIR}/data/bunny-lowres.ply)
  set_tests_properties(pm_browser PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  # The browser client (client/web): its JavaScript decoder's own tests under node, against
  # the real tools' files and decodes; and the three.js viewer streaming from a real server in
  # headless Chromium. Both skip without client/web's npm packages (scripts/setup.sh).
  find_program(PM_NODE node)
  if(PM_NODE)
    add_test(NAME pm_web_decoder
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/web_decoder_test.py
                     --node ${PM_NODE}
                     --build $<TARGET_FILE:pmstream-build>
                     --client $<TARGET_FILE:pmstream-client>
                     --sample ${PROJECT_SOURCE_DIR}/data/bunny-lowres.ply)
    set_tests_properties(pm_web_decoder PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
  else()
    message(WARNING "node not found: the pm_web_decoder test is not added "
                    "(scripts/setup.sh installs it)")
  endif()
  add_test(NAME pm_viewer
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/viewer_test.py
                   --build $<TARGET_FILE:pmstream-build>
                   --server $<TARGET_FILE:pmstream-server>
                   --sample ${PROJECT_SOURCE_DIR}/data/bunny-lowres.ply)
  set_tests_properties(pm_viewer PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
else()
  message(WARNING "python3 not found: the pm_reference_* conformance tests are not added "
                  "(scripts/setup.sh installs it)")
endif()
