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
# Eigen picks its fp32 kernels (AVX-512 here) at compile time, so a source build targets its
# own CPU by default; turn off for a binary that must run elsewhere (oneDNN dispatches at run
# time either way). Release's other flags are CMake's (-O3 -DNDEBUG) or the user's own.
option(POCE_NATIVE "Compile for this machine's CPU (-march=native)" ON)
if(POCE_NATIVE)
  add_compile_options(-march=native)
endif()

# The static libraries also go into the Python extension module.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(POCE_FUZZ "Build the libFuzzer target (needs clang)" OFF)
if(POCE_FUZZ)
  # Every library instrumented for coverage and the sanitizers: libFuzzer then sees the edges of
  # the parser and the checks it drives, not only the target's own.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
find_package(Protobuf REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)
include(CTest)  # BUILD_TESTING (on by default) and enable_testing()
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
endif()

add_subdirectory(proto)
add_subdirectory(shared)
add_subdirectory(specs)
add_subdirectory(envs)
add_subdirectory(nn)
add_subdirectory(agents)
add_subdirectory(collector)
add_subdirectory(trainer)
add_subdirectory(interop)
add_subdirectory(tools)
add_subdirectory(python)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
add_subdirectory(bench)
