cmake_minimum_required(VERSION 3.20)
project(pmstream VERSION 0.1.0 LANGUAGES CXX)

option(PM_BUILD_TESTS "Build the GoogleTest suites" ON)
option(PM_BUILD_BENCH "Build bench/ (needs meshoptimizer, OpenMesh, CGAL)" OFF)
option(PM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PM_WERROR "Treat warnings as errors" OFF)
option(PM_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz (needs clang)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Boost 1.74 REQUIRED)
find_package(draco REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED)  # TLS (wss, https) in the streaming server

# Warnings and sanitizers travel with this interface target, not global flags.
add_library(pm_options INTERFACE)
target_compile_features(pm_options INTERFACE cxx_std_20)
target_compile_options(pm_options INTERFACE -Wall -Wextra -Wpedantic)
if(PM_WERROR)
  target_compile_options(pm_options INTERFACE -Werror)
endif()
if(PM_SANITIZE)
  target_compile_options(pm_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                              -fno-sanitize-recover=undefined)
  target_link_options(pm_options INTERFACE -fsanitize=address,undefined)
endif()

# pm_sanitized_at_O0(FILE...): under the sanitizers these files build at -O0. They are Beast's
# WebSocket and HTTP session templates, the slowest units to compile (with ASan, -O1 takes 2.4
# times as long as -O0: 118 s against 49 s for ws_session_tcp.cpp), and the tests push little
# data through them, so the lost speed costs less test time than the compile saves.
function(pm_sanitized_at_O0)
  if(PM_SANITIZE)
    set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS -O0)
  endif()
endfunction()

# Debian's draco package exports the target under the name "draco::draco".
if(NOT TARGET draco::draco)
  message(FATAL_ERROR "draco::draco target not found")
endif()

add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(server)
add_subdirectory(client)

if(PM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(PM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(PM_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
