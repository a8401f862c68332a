# pm_precompute: the mesh -> .pm pipeline and pmstream-build's command line and reports, in a
# library so that tests can call them in process. The streaming server joins it here.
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
