# Benchmarks print throughput and ratios against a reference measured in the same run.
add_executable(shard_io_bench shard_io_bench.cc)
target_link_libraries(shard_io_bench PRIVATE poce_shared CLI11::CLI11)

add_executable(env_step_bench env_step_bench.cc)
target_link_libraries(env_step_bench PRIVATE poce_envs CLI11::CLI11)

add_executable(collect_bench collect_bench.cc)
target_link_libraries(collect_bench PRIVATE poce_collector CLI11::CLI11)

add_executable(nn_bench nn_bench.cc)
target_link_libraries(nn_bench PRIVATE poce_nn CLI11::CLI11)

add_executable(poce_update_bench poce_update_bench.cc)
target_link_libraries(poce_update_bench PRIVATE poce_algorithms CLI11::CLI11)

add_executable(gemm_shapes_bench gemm_shapes_bench.cc)
target_link_libraries(gemm_shapes_bench PRIVATE poce_nn CLI11::CLI11)

add_executable(behaviour_train_bench behaviour_train_bench.cc)
target_link_libraries(behaviour_train_bench PRIVATE poce_agents CLI11::CLI11)
