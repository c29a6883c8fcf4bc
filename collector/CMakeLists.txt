# collect: behaviour policies, the phi mix, sharded parallel collection.
add_library(poce_collector STATIC behaviour.cc collect.cc)
target_include_directories(poce_collector PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(poce_collector PUBLIC poce_envs Threads::Threads)

add_executable(collect main.cc slurm.cc)
target_link_libraries(collect PRIVATE poce_collector CLI11::CLI11)
