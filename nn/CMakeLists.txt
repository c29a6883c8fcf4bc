# The network core both halves use: dense layers, policies, losses, optimisers, the matrix
# engines (Eigen fp32, oneDNN bf16) and checkpoint and policy files.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# oneDNN (libdnnl-dev) by hand: Debian's CMake package config demands OpenCL for a GPU
# runtime the CPU matmuls here never use.
find_path(DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.hpp REQUIRED)
find_library(DNNL_LIBRARY dnnl REQUIRED)
find_package(OpenMP REQUIRED)
add_library(poce_nn STATIC bf16_kernels.cc checkpoint.cc matmul.cc policy_file.cc)
# Our bf16 kernels are built for AVX-512 BF16 whatever the target, and run only where the CPU has it.
set_source_files_properties(bf16_kernels.cc PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512bw;-mavx512vl;-mavx512dq;-mavx512bf16;-Wno-uninitialized;-Wno-maybe-uninitialized")
# (GCC 12 flags the intrinsics headers' own undefined-vector idiom as uninitialised)
target_include_directories(poce_nn PUBLIC ${PROJECT_SOURCE_DIR})
# Threads split a step into independent networks (shared/workers.h), each on single-threaded
# Eigen (whose threaded GEMM heap-allocates its blocks); GEMM blocks stay on the stack below
# this limit, so a training step allocates nothing.
target_link_libraries(poce_nn PUBLIC poce_shared Eigen3::Eigen Threads::Threads ${DNNL_LIBRARY} OpenMP::OpenMP_CXX)
target_include_directories(poce_nn SYSTEM PUBLIC ${DNNL_INCLUDE_DIR})
target_compile_definitions(poce_nn PUBLIC EIGEN_DONT_PARALLELIZE EIGEN_STACK_ALLOCATION_LIMIT=4194304)
