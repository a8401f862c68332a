# pm_proto: the one byte format (.pm files and wire chunks), encoders and hardened decoders.
file(GLOB PM_PROTO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(pm_proto STATIC ${PM_PROTO_SOURCES})
add_library(pm::proto ALIAS pm_proto)
target_include_directories(pm_proto PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(pm_proto PUBLIC pm_common PRIVATE draco::draco)
# The placement prediction of VSPL encoding 3 must round exactly as PROTOCOL.md says, on every
# target: no fused multiply-adds.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/placement_predict.cpp PROPERTIES
                            COMPILE_OPTIONS "-ffp-contract=off")
