cmake_minimum_required(VERSION 3.20)
project(atlasgs LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(ATLASGS_BUILD_TESTS "Build unit tests" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer for our own code (`./run test --sanitize`, its own
# build folder); the libraries (torch, Open3D) stay uninstrumented.
option(ATLASGS_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(ATLASGS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# libFuzzer harnesses (`./run fuzz`, its own build folder, clang only): every source instrumented
# for coverage and ASan+UBSan; only the harness targets (src/atlasgs/fuzz) are meant to be built.
option(ATLASGS_FUZZ "Build the libFuzzer harnesses (clang)" OFF)
if(ATLASGS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ATLASGS_FUZZ needs clang (libFuzzer): configure with CMAKE_CXX_COMPILER=clang++-14")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Torch REQUIRED)
find_package(Open3D REQUIRED)
find_package(Eigen3 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenMP REQUIRED)
# libzip-dev ships a CMake config that references tools from another package (zipcmp): find it directly.
find_library(ZIP_LIBRARY zip REQUIRED)
find_package(embree 3 REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)
if(ATLASGS_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()
find_package(benchmark QUIET)

include(cmake/atlasgs_helpers.cmake)

add_subdirectory(src/atlasgs)
