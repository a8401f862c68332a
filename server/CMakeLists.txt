# The precompute tool (mesh -> .pm). The streaming server joins it here.
add_executable(pmstream-build precompute/build_main.cpp)
target_link_libraries(pmstream-build PRIVATE pm_proto pm_common nlohmann_json::nlohmann_json)
