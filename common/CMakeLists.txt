# pm_common: mesh, IO, clean-up, quantization, quadrics, the PM builder and reconstruction.
file(GLOB PM_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(pm_common STATIC ${PM_COMMON_SOURCES})
add_library(pm::common ALIAS pm_common)
target_include_directories(pm_common PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(pm_common PUBLIC pm_options PRIVATE draco::draco nlohmann_json::nlohmann_json)
