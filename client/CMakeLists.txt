# pm_client: the client mesh library (streaming reconstruction, render buffers, geomorphs, LOD
# selection). Decoder side only.
file(GLOB PM_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib/*.cpp)
add_library(pm_client STATIC ${PM_CLIENT_SOURCES})
add_library(pm::client ALIAS pm_client)
target_include_directories(pm_client PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(pm_client PUBLIC pm_proto pm_common)

# pm_client_cli: the pmstream-client subcommands (decode, info), in a library so that tests can
# call their parts in process. Decoder side only: it links no encoder code.
add_library(pm_client_cli STATIC
  cli/cli_common.cpp
  cli/decode_command.cpp
  cli/info_command.cpp
  cli/lod_writer.cpp
  cli/pm_reader.cpp)
add_library(pm::client_cli ALIAS pm_client_cli)
target_include_directories(pm_client_cli PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(pm_client_cli PUBLIC pm_client pm_proto pm_common PRIVATE nlohmann_json::nlohmann_json)

# The client command line: decode and info on .pm files (fetch and load come with the network
# client).
add_executable(pmstream-client cli/client_main.cpp)
target_link_libraries(pmstream-client PRIVATE pm_client_cli pm_client_net)

# pm_client_net: the network client and the fetch and load subcommands.
add_subdirectory(net)
