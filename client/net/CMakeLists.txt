# pm_client_net: the network client (WebSocket over TCP or TLS, proto/PROTOCOL.md section 6;
# .pm files by HTTP GET, 6.6)
# and the pmstream-client subcommands built on it (fetch, load). Decoder side only.
add_library(pm_client_net STATIC
  byte_rate.cpp
  chunk_counter.cpp
  fetch_args.cpp
  fetch_command.cpp
  http_fetch.cpp
  latency_stats.cpp
  load_args.cpp
  load_command.cpp
  load_report.cpp
  payload_sink.cpp
  server_messages.cpp
  stream_receiver.cpp
  stream_session.cpp
  stream_session_tcp.cpp
  stream_session_tls.cpp
  url.cpp
  ws_frame_reader.cpp)
add_library(pm::client_net ALIAS pm_client_net)
pm_sanitized_at_O0(http_fetch.cpp stream_session_tcp.cpp stream_session_tls.cpp)
target_include_directories(pm_client_net PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(pm_client_net
  PUBLIC pm_client_cli pm_proto pm_common Boost::headers OpenSSL::SSL OpenSSL::Crypto
         Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json)
# The same Beast settings as pm_server (server/CMakeLists.txt): a test links both, and Beast's
# string_view type must be the same in every translation unit.
target_compile_definitions(pm_client_net PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW
                           BOOST_ASIO_NO_DEPRECATED)
