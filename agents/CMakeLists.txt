# The online learner that makes behaviour agents (PPO, PPO-Lagrangian) on the batched tasks,
# and its binary, train-behaviour.
add_library(poce_agents STATIC learner.cc)
target_include_directories(poce_agents PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(poce_agents PUBLIC poce_nn poce_envs)

add_executable(train-behaviour train_behaviour_main.cc)
target_link_libraries(train-behaviour PRIVATE poce_agents CLI11::CLI11)
