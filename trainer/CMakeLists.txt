# The trainer in layers: the network core (nn/), the algorithms and their building blocks
# (algorithms/, POCE in algorithms/poce/), and the run (run/: loop, settings, registry, inputs,
# evaluation, the two mains).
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

add_library(poce_trainer STATIC
  algorithms/bc.cc algorithms/bcq.cc algorithms/ccrr.cc algorithms/cpq.cc algorithms/dynamics_model.cc algorithms/latent_model.cc algorithms/settings_flags.cc
  algorithms/poce/poce.cc algorithms/poce/levers.cc algorithms/poce/offline_check.cc algorithms/poce/online_check.cc algorithms/poce/model_check.cc
  run/evaluate.cc run/inputs.cc run/run.cc run/diagnostics.cc run/run_dir.cc run/registry.cc run/settings.cc)
target_link_libraries(poce_trainer PUBLIC poce_nn poce_envs CLI11::CLI11)

add_executable(train run/train_main.cc)
target_link_libraries(train PRIVATE poce_trainer CLI11::CLI11)
add_executable(evaluate run/evaluate_main.cc)
target_link_libraries(evaluate PRIVATE poce_trainer CLI11::CLI11)
add_executable(model run/model_main.cc)
target_link_libraries(model PRIVATE poce_trainer CLI11::CLI11)
