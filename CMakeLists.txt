cmake_minimum_required(VERSION 3.22)
project(tryon VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  # Geometry code is 10-50x slower unoptimised; tests and benchmarks both want Release.
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# The binaries land at the top of the build tree: build/tryon-server, build/tryon, build/health_probe.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

option(TRYON_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TRYON_BUILD_BENCH "Build the Google Benchmark programs" ON)
set(TRYON_SANITIZE "" CACHE STRING "Sanitizers to build with: address,undefined or thread")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

add_compile_options(-Wall -Wextra)
if(TRYON_SANITIZE)
  add_compile_options(-fsanitize=${TRYON_SANITIZE} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${TRYON_SANITIZE})
endif()

find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CGAL REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
# METIS (Debian's libmetis-dev ships no CMake package): the nested-dissection ordering of
# core/util/sparse_cholesky.h.
find_path(METIS_INCLUDE_DIR metis.h REQUIRED)
find_library(METIS_LIBRARY metis REQUIRED)

# Where tests and benchmarks find the shared real data (never copied into the repo).
set(TRYON_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Directory of the shared real data")

option(TRYON_FUZZ "libFuzzer targets (clang)" OFF)

add_subdirectory(proto)
# A fuzz build compiles only the sources its targets need, with ASan and UBSan (tests/fuzz).
if(NOT TRYON_FUZZ)
  add_subdirectory(core)
  add_subdirectory(server)
  add_subdirectory(client)
endif()
if(TRYON_BUILD_TESTS AND NOT TRYON_FUZZ)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  add_subdirectory(tests)
endif()
if(TRYON_BUILD_BENCH AND NOT TRYON_FUZZ)
  find_package(benchmark CONFIG REQUIRED)
  add_subdirectory(bench)
endif()
if(TRYON_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
