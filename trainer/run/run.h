#pragma once
// The training run: configuration, the loop with logging, evaluation, checkpoints and
// resumption, shared by `train` and the tests.
#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "trainer/algorithms/algorithm.h"
#include "trainer/algorithms/training_config.h"
#include "trainer/run/diagnostics.h"
#include "trainer/run/evaluate.h"
#include "trainer/run/inputs.h"
#include "trainer/algorithms/registry.h"
#include "trainer/run/settings.h"
#include "trainer/algorithms/simulator_training.h"

namespace poce::trainer {

struct RunConfig {
  std::string data;            // dataset directory
  std::string algo = "poce";   // poce | bcq-lag | ccrr | cpq-lag | bc | bc-safe
  std::string out;             // run directory
  int64_t steps = 1000;
  uint64_t seed = 0;
  int64_t eval_every = 0;      // 0: only at the end
  int64_t log_every = 100;
  int64_t checkpoint_every = 1000;  // latest.ckpt between evaluations too (0: only at evaluations)
  EvalConfig eval;
  TrainingConfig training;                 // networks, learning rates, limits, threads
  AlgorithmSettings algorithm_settings;    // each algorithm's own (registry.h)
  // Matrix precision of every network's GEMMs: fp32 (Eigen), bf16 (oneDNN, fp32 accumulation)
  // or auto (bf16 where the CPU multiplies bf16 natively); recorded resolved in config.txt.
  std::string precision = "auto";
  bool normalize_obs = true;
  // Every algorithm learns from rewards times this ("auto": 1 / the per-step reward's std, so
  // that CQL's weight and the entropy weight mean the same on every task; config.txt keeps
  // "auto", so that runs on different data share one label); the critics' reported values
  // are in the task's own units.
  std::string reward_scale = "1";
  double reward_scale_value = 1.0;  // the number it resolved to on the run's data (run.json)
  // Observation dimensions the networks never see: "auto" is default_obs_exclude(task),
  // "none" keeps every one; resolved to names in config.txt.
  std::vector<std::string> obs_exclude{"auto"};
  // D_bar from the dataset header's cost limit instead of training.statewise_limit (`train`
  // sets it when --statewise-limit is not given).
  bool statewise_limit_from_data = false;
  // A checkpoint (or run directory: its latest) whose networks, optimiser state, input
  // normalisation and reward scale a fresh run starts from, at step 0 on --data.
  std::string init_from;
  bool resume = false;
  bool resume_other_data = false;  // with resume: continue although --data is not the run's dataset
  bool force = false;
};

// Builds the algorithm for a dataset's dimensions.
std::unique_ptr<Algorithm> make_algorithm(const RunConfig& config, int obs_dim, int action_dim, int num_costs);

struct RunResult {
  int64_t steps_done = 0;
  EvalResult final_eval;
  bool evaluated = false;
  bool interrupted = false;  // stopped by `interrupt`, with latest.ckpt at steps_done
  bool already_complete = false;  // resumed at its last step: nothing was done
  double seconds = 0;  // the training loop's wall time in this process
  std::optional<SimulatorUse> simulator_use;  // where training used the simulator
};

// Where a run stands, for its progress line: passed after every update step (a caller builds
// text from it only when a line is due).
struct TrainingProgress {
  int64_t step = 0, steps = 0;  // done, of the run's total
  double rate = 0;              // update steps per second in this process
  std::vector<std::pair<std::string, double>> latest;  // the last metrics line's means (losses, POCE's branch shares)
  int64_t eval_step = -1;       // the last evaluation's step; -1 before the first
  double eval_reward = 0, eval_cost = 0;  // its mean reward and its worst cost's mean
  std::string eval_summary;     // its result line
  bool evaluated = false;       // that evaluation finished at this very step
};

// Trains, logging to RUN/metrics.jsonl, evaluating every eval_every steps and at the end,
// keeping RUN/checkpoints/latest.ckpt (also every checkpoint_every steps) and best.ckpt.
// `progress` is called after each step (the final evaluation is the result's); once `interrupt` is set, the run checkpoints the step
// it finished and returns. A resumed run writes the same files as one never stopped.
RunResult run_training(const RunConfig& config, const std::function<void(const TrainingProgress&)>& progress = {},
                       const std::atomic<bool>* interrupt = nullptr);

// The algorithm saved in a run's checkpoint, rebuilt from its configuration, for `evaluate`.
struct LoadedAlgorithm {
  std::string task;
  RunConfig config;  // the run's, from the checkpoint's settings
  InputTransform inputs;
  std::unique_ptr<Algorithm> algorithm;
  std::unique_ptr<Actor> actor;  // on raw (s, M): the checkpoint's input transform, then the algorithm's actor
  int64_t step = 0;
  double reward_scale = 0;  // what the critics' rewards were multiplied by; 0 where the checkpoint predates it
};
LoadedAlgorithm load_algorithm(const std::string& checkpoint_path);

}  // namespace poce::trainer
