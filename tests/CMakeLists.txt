include(GoogleTest)

add_executable(format_tests
  crc32c_test.cc
  shard_test.cc
  golden_test.cc
  python_reader_test.cc
  fuzz_test.cc
  shards_tool_test.cc
  fuzz/shard_reader_fuzz.cc)
target_link_libraries(format_tests PRIVATE poce_shared GTest::gtest GTest::gmock GTest::gtest_main)
target_compile_definitions(format_tests PRIVATE
  POCE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  POCE_SHARDS_BINARY="$<TARGET_FILE:shards>")
add_dependencies(format_tests poce_proto shards)
gtest_discover_tests(format_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

if(POCE_FUZZ)
  add_subdirectory(fuzz)
endif()

add_executable(envs_tests envs_test.cc)
target_link_libraries(envs_tests PRIVATE poce_envs GTest::gtest GTest::gmock GTest::gtest_main)
gtest_discover_tests(envs_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

add_executable(collector_tests collector_test.cc)
target_link_libraries(collector_tests PRIVATE poce_collector GTest::gtest GTest::gmock GTest::gtest_main)
target_compile_definitions(collector_tests PRIVATE POCE_COLLECT_BINARY="$<TARGET_FILE:collect>")
add_dependencies(collector_tests collect)
gtest_discover_tests(collector_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration)

add_executable(agents_tests agents_test.cc)
target_link_libraries(agents_tests PRIVATE poce_agents GTest::gtest GTest::gmock GTest::gtest_main)
gtest_discover_tests(agents_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

add_executable(train_behaviour_tests train_behaviour_test.cc)
target_link_libraries(train_behaviour_tests PRIVATE poce_shared GTest::gtest GTest::gmock GTest::gtest_main)
target_compile_definitions(train_behaviour_tests PRIVATE POCE_TRAIN_BEHAVIOUR_BINARY="$<TARGET_FILE:train-behaviour>"
                           POCE_COLLECT_BINARY="$<TARGET_FILE:collect>")
add_dependencies(train_behaviour_tests train-behaviour collect)
gtest_discover_tests(train_behaviour_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration)

add_executable(nn_tests nn_test.cc bf16_test.cc bf16_kernels_test.cc)
target_link_libraries(nn_tests PRIVATE poce_nn GTest::gtest GTest::gmock GTest::gtest_main)
gtest_discover_tests(nn_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

add_executable(nn_alloc_tests nn_alloc_test.cc)
target_link_libraries(nn_alloc_tests PRIVATE poce_nn GTest::gtest GTest::gtest_main)
gtest_discover_tests(nn_alloc_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# The algorithms layer alone: linked without the simulator, so the layer is the linker's to keep.
add_executable(algorithms_layer_tests algorithms_layer_test.cc)
target_link_libraries(algorithms_layer_tests PRIVATE poce_algorithms GTest::gtest GTest::gtest_main)
gtest_discover_tests(algorithms_layer_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# The trainer's tests by subject: unit (each algorithm, settings, inputs: in-process, seconds)
# and integration (the run loop, the online check, train and evaluate as binaries).
foreach(tier unit integration)
  if(tier STREQUAL "unit")
    set(sources trainer_poce_test.cc trainer_bc_test.cc trainer_bcq_test.cc trainer_ccrr_test.cc trainer_cpq_test.cc dynamics_model_test.cc
                trainer_settings_test.cc inputs_test.cc)
  else()
    set(sources trainer_run_test.cc online_check_test.cc model_check_test.cc)
  endif()
  add_executable(trainer_${tier}_tests ${sources})
  target_link_libraries(trainer_${tier}_tests PRIVATE poce_trainer poce_collector GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(trainer_${tier}_tests PRIVATE POCE_TRAIN_BINARY="$<TARGET_FILE:train>"
                             POCE_RENDER_BINARY="$<TARGET_FILE:render_episode>" POCE_EVALUATE_BINARY="$<TARGET_FILE:evaluate>"
                             POCE_MODEL_BINARY="$<TARGET_FILE:model>")
  add_dependencies(trainer_${tier}_tests train evaluate render_episode model)
  gtest_discover_tests(trainer_${tier}_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${tier})
endforeach()

# One damaged corpus through the C++ and the Python reader: they reject the same files.
add_executable(reader_corpus reader_corpus.cc)
target_link_libraries(reader_corpus PRIVATE poce_shared)
add_test(NAME reader_corpus_py COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/reader_corpus_test.py $<TARGET_FILE:reader_corpus>
         $<TARGET_FILE:shards>)
set_tests_properties(reader_corpus_py PROPERTIES LABELS integration)
add_test(NAME writer_py COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/writer_test.py $<TARGET_FILE:shards> $<TARGET_FILE:train>)
set_tests_properties(writer_py PROPERTIES LABELS integration)
# One writer per output and --resume only where a run is (issue 51); mounts a tmpfs where it may.
add_test(NAME one_writer_py COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/one_writer_test.py $<TARGET_FILE:collect>
         $<TARGET_FILE:train> $<TARGET_FILE:shards>)
set_tests_properties(one_writer_py PROPERTIES LABELS integration)
add_test(NAME report_py COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report_test.py)
add_test(NAME sweep_py COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/sweep_test.py)
# Issue 37 on a live local Slurm cluster; skipped (exit 77, said in its output) without root or the packages.
add_test(NAME cluster_py COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cluster_test.py $<TARGET_FILE:collect> $<TARGET_FILE:train>
         $<TARGET_FILE:shards>)
set_tests_properties(cluster_py PROPERTIES LABELS integration SKIP_RETURN_CODE 77 TIMEOUT 900)

add_executable(interop_tests interop_test.cc)
target_link_libraries(interop_tests PRIVATE poce_interop GTest::gtest GTest::gmock GTest::gtest_main)
gtest_discover_tests(interop_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
add_test(NAME interop_py COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/interop_test.py
  $<TARGET_FILE:shards> $<TARGET_FILE:train> $<TARGET_FILE:collect>)

# The Python package: the batched tasks from build/python, and the reader installed into a venv.
add_test(NAME python_env_py COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_env_test.py $<TARGET_FILE:collect> $<TARGET_FILE:shards>)
set_tests_properties(python_env_py PROPERTIES ENVIRONMENT "PYTHONPATH=${POCE_PYTHON_DIR}")
add_test(NAME python_package_py COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_package_test.py
  ${POCE_PYTHON_PROTO_DIR}/poce/shard_pb2.py)

# Tiers: `ctest -L unit` (in-process, under a minute), `ctest -L integration` (binaries, the
# simulator, Python); scripts/test.sh runs both.
set_tests_properties(report_py sweep_py interop_py python_env_py python_package_py PROPERTIES LABELS integration)

# What fuzzing found, one test per finding (the inputs: tests/fuzz/regressions/).
add_executable(fuzz_findings_tests fuzz_findings_test.cc)
target_link_libraries(fuzz_findings_tests PRIVATE poce_trainer poce_interop PkgConfig::LIBZIP GTest::gtest GTest::gmock GTest::gtest_main)
target_compile_definitions(fuzz_findings_tests PRIVATE POCE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(fuzz_findings_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
