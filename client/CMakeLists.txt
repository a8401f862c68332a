# pm_client_cli: the pmstream-client subcommands (decode, info), in a library so that tests can
# call their parts in process. Decoder side only: it links no encoder code.
add_library(pm_client_cli STATIC
  cli/cli_common.cpp
  cli/decode_command.cpp
  cli/info_command.cpp
  cli/lod_select.cpp
  cli/pm_reader.cpp)
add_library(pm::client_cli ALIAS pm_client_cli)
target_include_directories(pm_client_cli PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(pm_client_cli PUBLIC pm_proto pm_common PRIVATE nlohmann_json::nlohmann_json)

# The client command line: decode and info on .pm files (fetch and load come with the network
# client).
add_executable(pmstream-client cli/client_main.cpp)
target_link_libraries(pmstream-client PRIVATE pm_client_cli)
