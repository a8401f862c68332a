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

# --- tools (pmstream-build, pmstream-client) -------------------------------------------------
# tools_tests runs the real executables (paths below) and unit-tests their in-process parts.
pm_add_test_suite(tools_tests tools pm_precompute pm_client_cli pm_proto pm_common)
target_compile_definitions(tools_tests PRIVATE
  PM_BUILD_EXE="$<TARGET_FILE:pmstream-build>"
  PM_CLIENT_EXE="$<TARGET_FILE:pmstream-client>")
add_dependencies(tools_tests pmstream-build pmstream-client)
