# pm_bench_simplify: the simplification benchmark (bench/RESULTS.md). meshoptimizer, OpenMesh and
# CGAL are benchmark-only dependencies: they are found here and nowhere else.
find_package(meshoptimizer REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(CGAL REQUIRED)
# CGAL's Garland-Heckbert policies solve their 4x4 systems with Eigen.
find_package(Eigen3 3.1 REQUIRED)
include(CGAL_Eigen3_support)
if(NOT TARGET CGAL::Eigen3_support)
  message(FATAL_ERROR "bench needs Eigen 3 (libeigen3-dev) for CGAL's Garland-Heckbert policies")
endif()

add_executable(pm_bench_simplify
  bench_simplify.cpp
  heap_counter.cpp
  metro.cpp
  metro_self_test.cpp
  simplifier.cpp
  simplify_cgal.cpp
  simplify_meshopt.cpp
  simplify_openmesh.cpp
  simplify_pmstream.cpp
  triangle_grid.cpp)
target_link_libraries(pm_bench_simplify PRIVATE
  pm_common
  meshoptimizer::meshoptimizer
  OpenMeshTools
  CGAL::CGAL
  CGAL::Eigen3_support
  nlohmann_json::nlohmann_json)
# g++ 12 warns inside CGAL's Eigen property maps (a false maybe-uninitialized), which -Werror
# would turn into a failed bench build.
set_source_files_properties(simplify_cgal.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)

# pm_vsplit_stats: entropy of the vertex-split fields of a built PM (codec design numbers).
add_executable(pm_vsplit_stats vsplit_stats.cpp)
target_link_libraries(pm_vsplit_stats PRIVATE pm_common)

# pm_bench_codec: the whole stream (Draco base + coded vsplits) against draco_encoder, decode
# time against Draco's decoder, and rate-distortion against a Draco-encoded meshopt LOD chain.
add_executable(pm_bench_codec bench_codec.cpp process_timing.cpp metro.cpp triangle_grid.cpp simplifier.cpp heap_counter.cpp)
target_link_libraries(pm_bench_codec PRIVATE pm_precompute pm_proto pm_common meshoptimizer::meshoptimizer
                      draco::draco)

# pm_bench_apply: the client's vertex-split apply rate (LodMesh, render buffers with normals and
# change lists, coarsen, whole-stream feed, geomorphs). Needs none of the peer libraries.
add_executable(pm_bench_apply bench_apply.cpp)
target_link_libraries(pm_bench_apply PRIVATE pm_client pm_proto pm_common)
