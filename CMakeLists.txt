cmake_minimum_required(VERSION 3.21)
project(poce_bullet VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Fused multiply-add contraction would make results depend on the compiler's choices: keep it off.
add_compile_options(-Wall -Wextra -ffp-contract=off)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -march=native -DNDEBUG")

option(POCE_FUZZ "Build the libFuzzer target (needs clang)" OFF)

find_package(PkgConfig REQUIRED)
find_package(Protobuf REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)

enable_testing()

add_subdirectory(proto)
add_subdirectory(shared)
add_subdirectory(envs)
add_subdirectory(collector)
add_subdirectory(trainer)
add_subdirectory(interop)
add_subdirectory(tools)
add_subdirectory(tests)
add_subdirectory(bench)
