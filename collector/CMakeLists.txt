# collect: behaviour policies, the phi mix, sharded parallel collection.
add_library(poce_collector STATIC behaviour.cc collect.cc)
target_include_directories(poce_collector PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(poce_collector PUBLIC poce_envs poce_nn Threads::Threads)
# Where `collect --behaviour trained` finds the shipped agents (agents/trained/).
target_compile_definitions(poce_collector PRIVATE POCE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(collect main.cc slurm.cc)
target_link_libraries(collect PRIVATE poce_collector CLI11::CLI11)
