# The trainer: the network core (nn/) and the algorithms.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# oneDNN (libdnnl-dev) by hand: Debian's CMake package config demands OpenCL for a GPU
# runtime the CPU matmuls here never use.
find_path(DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.hpp REQUIRED)
find_library(DNNL_LIBRARY dnnl REQUIRED)
find_package(OpenMP REQUIRED)
add_library(poce_nn STATIC nn/checkpoint.cc nn/matmul.cc)
target_include_directories(poce_nn PUBLIC ${PROJECT_SOURCE_DIR})
# Threads split a step into independent networks (nn/workers.h), each on single-threaded
# Eigen (whose threaded GEMM heap-allocates its blocks); GEMM blocks stay on the stack below
# this limit, so a training step allocates nothing.
target_link_libraries(poce_nn PUBLIC poce_shared Eigen3::Eigen Threads::Threads ${DNNL_LIBRARY} OpenMP::OpenMP_CXX)
target_include_directories(poce_nn SYSTEM PUBLIC ${DNNL_INCLUDE_DIR})
target_compile_definitions(poce_nn PUBLIC EIGEN_DONT_PARALLELIZE EIGEN_STACK_ALLOCATION_LIMIT=4194304)

add_library(poce_trainer STATIC poce.cc bc.cc bcq.cc ccrr.cc cpq.cc evaluate.cc inputs.cc online_check.cc run.cc run_dir.cc registry.cc settings.cc)
target_link_libraries(poce_trainer PUBLIC poce_nn poce_envs CLI11::CLI11)

add_executable(train train_main.cc)
target_link_libraries(train PRIVATE poce_trainer CLI11::CLI11)
add_executable(evaluate evaluate_main.cc)
target_link_libraries(evaluate PRIVATE poce_trainer CLI11::CLI11)
