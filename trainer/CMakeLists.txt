# The trainer in two layers over the network core (../nn): the algorithms and their building
# blocks (algorithms/, POCE in algorithms/poce/; no simulator: the online check gets its
# episodes through an interface run/ implements, and the library does not link envs/), and the
# run (run/: loop, settings, inputs, evaluation in the simulator, the mains).
add_library(poce_algorithms STATIC
  algorithms/bc.cc algorithms/bcq.cc algorithms/ccrr.cc algorithms/cpq.cc algorithms/dynamics_model.cc algorithms/episode_sums.cc
  algorithms/registry.cc algorithms/settings_flags.cc
  algorithms/poce/poce.cc algorithms/poce/levers.cc algorithms/poce/offline_check.cc algorithms/poce/online_check.cc algorithms/poce/model_check.cc)
target_link_libraries(poce_algorithms PUBLIC poce_nn CLI11::CLI11)

add_library(poce_trainer STATIC
  run/evaluate.cc run/inputs.cc run/run.cc run/diagnostics.cc run/run_dir.cc run/settings.cc)
target_link_libraries(poce_trainer PUBLIC poce_algorithms poce_envs CLI11::CLI11)

add_executable(train run/train_main.cc)
target_link_libraries(train PRIVATE poce_trainer CLI11::CLI11)
add_executable(evaluate run/evaluate_main.cc)
target_link_libraries(evaluate PRIVATE poce_trainer CLI11::CLI11)
add_executable(model run/model_main.cc)
target_link_libraries(model PRIVATE poce_trainer CLI11::CLI11)
