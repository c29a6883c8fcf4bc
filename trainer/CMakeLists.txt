# The trainer: the network core (nn/) and the algorithms.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
add_library(poce_nn STATIC nn/checkpoint.cc)
target_include_directories(poce_nn PUBLIC ${PROJECT_SOURCE_DIR})
# Threads split a step into independent networks (nn/workers.h), each on single-threaded
# Eigen (whose threaded GEMM heap-allocates its blocks); GEMM blocks stay on the stack below
# this limit, so a training step allocates nothing.
target_link_libraries(poce_nn PUBLIC poce_shared Eigen3::Eigen Threads::Threads)
target_compile_definitions(poce_nn PUBLIC EIGEN_DONT_PARALLELIZE EIGEN_STACK_ALLOCATION_LIMIT=4194304)
