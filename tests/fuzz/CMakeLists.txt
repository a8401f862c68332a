# libFuzzer targets (tests/fuzz/README.md). Configure a separate build folder with clang:
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DPM_BUILD_FUZZERS=ON -DPM_BUILD_TESTS=OFF
# scripts/fuzz.sh does that, makes the seed corpora and runs each fuzzer for a bounded time.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PM_BUILD_FUZZERS needs clang (libFuzzer): configure with "
                      "-DCMAKE_CXX_COMPILER=clang++ in a separate build folder")
endif()

# Every project library and tool gets coverage instrumentation plus ASan/UBSan through
# pm_options (duplicating PM_SANITIZE's flags when both are on is harmless). UBSan must not
# recover, so libFuzzer sees a report as a crash. -UNDEBUG: a failed assert on untrusted bytes is
# a finding too, so asserts stay on even in the default Release build.
set(PM_FUZZ_SANITIZERS address,undefined)
target_compile_options(pm_options INTERFACE
  -fsanitize=fuzzer-no-link,${PM_FUZZ_SANITIZERS} -fno-sanitize-recover=undefined
  -fno-omit-frame-pointer -g -UNDEBUG)
# The tools link without libFuzzer's main; the sanitizer runtimes define the coverage hooks.
target_link_options(pm_options INTERFACE -fsanitize=${PM_FUZZ_SANITIZERS})

# pm_add_fuzzer(name source libs...): a libFuzzer executable (libFuzzer provides main()).
function(pm_add_fuzzer name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endfunction()

pm_add_fuzzer(pm_decode_fuzzer pm_decode_fuzzer.cpp pm_proto pm_common)
pm_add_fuzzer(mesh_read_fuzzer mesh_read_fuzzer.cpp pm_proto pm_common)
# The frame parser alone (it needs nothing of the network client's other parts).
pm_add_fuzzer(ws_frames_fuzzer ws_frames_fuzzer.cpp pm_common)
target_sources(ws_frames_fuzzer PRIVATE ${PROJECT_SOURCE_DIR}/client/net/ws_frame_reader.cpp)
target_include_directories(ws_frames_fuzzer PRIVATE ${PROJECT_SOURCE_DIR})

# Writes the seed corpora (scripts/make_fuzz_seeds.sh runs it); an ordinary executable.
# Draco encodes the KHR_draco_mesh_compression seed; test_meshes.cpp has the named tiny meshes.
add_executable(pm_fuzz_seeds make_seeds.cpp ${PROJECT_SOURCE_DIR}/tests/test_meshes.cpp)
target_include_directories(pm_fuzz_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(pm_fuzz_seeds PRIVATE PM_SAMPLE_DIR="${PROJECT_SOURCE_DIR}/data")
target_link_libraries(pm_fuzz_seeds PRIVATE pm_proto pm_common draco::draco)
