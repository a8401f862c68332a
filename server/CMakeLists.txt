# pm_precompute: the mesh -> .pm pipeline and pmstream-build's command line and reports, in a
# library so that tests can call them in process.
add_library(pm_precompute STATIC
  precompute/build_args.cpp
  precompute/build_report.cpp
  precompute/precompute.cpp
  precompute/progress_bar.cpp)
add_library(pm::precompute ALIAS pm_precompute)
target_include_directories(pm_precompute PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(pm_precompute PUBLIC pm_proto pm_common nlohmann_json::nlohmann_json)

# The precompute tool (mesh -> .pm).
add_executable(pmstream-build precompute/build_main.cpp)
target_link_libraries(pmstream-build PRIVATE pm_precompute)

# pm_server: the streaming server (HTTP + WebSocket on Boost.Beast, TLS with OpenSSL), in a
# library so that tests can run it in process on an ephemeral port.
file(GLOB PM_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/net/*.cpp)
list(REMOVE_ITEM PM_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/net/server_main.cpp)
add_library(pm_server STATIC ${PM_SERVER_SOURCES})
add_library(pm::server ALIAS pm_server)
pm_sanitized_at_O0(net/http_session.cpp net/ws_session_tcp.cpp net/ws_session_tls.cpp)
target_include_directories(pm_server PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(pm_server PUBLIC pm_precompute pm_proto pm_common Boost::headers
                      OpenSSL::SSL OpenSSL::Crypto Threads::Threads nlohmann_json::nlohmann_json)
# Beast's own header-only build settings: no deprecated names, separate compilation off.
target_compile_definitions(pm_server PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW
                           BOOST_ASIO_NO_DEPRECATED)

# The streaming server.
add_executable(pmstream-server net/server_main.cpp)
target_link_libraries(pmstream-server PRIVATE pm_server)
