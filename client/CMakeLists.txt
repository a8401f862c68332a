# The client command line: decode and info on .pm files (fetch and load come with the network client).
add_executable(pmstream-client cli/client_main.cpp)
target_link_libraries(pmstream-client PRIVATE pm_proto pm_common nlohmann_json::nlohmann_json)
