# The trainer in layers over the network core (../nn): the algorithms and their building blocks
# (algorithms/, POCE in algorithms/poce/), and the run (run/: loop, settings, registry, inputs,
# evaluation, the two mains).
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
