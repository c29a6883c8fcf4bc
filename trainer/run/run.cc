#include "trainer/run/run.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <sstream>

#include "shared/dataset.h"
#include "shared/error.h"
#include "shared/output_lock.h"
#include "shared/record_file.h"
#include "specs/task_specs.h"
#include "trainer/algorithms/branching_check.h"
#include "trainer/algorithms/model_training.h"
#include "nn/matmul.h"
#include "trainer/algorithms/registry.h"
#include "trainer/run/run_dir.h"
#include "trainer/algorithms/simulator_training.h"

namespace poce::trainer {
namespace fs = std::filesystem;

namespace {

// The largest observation, action or cost count a checkpoint may claim (ours are at most 100).
constexpr int kMaxDimension = 1 << 20;

// Resolves --obs-exclude against the dataset's names, fits the normalisation on the training
// data (or takes `trained`, the one of the checkpoint the run starts from), and rewrites its
// observations in place to what the networks see.
InputTransform prepare_inputs(RunConfig& c, Dataset& dataset, const InputTransform* trained) {
  if (c.obs_exclude == std::vector<std::string>{"auto"}) c.obs_exclude = default_obs_exclude(dataset.header.task());
  if (c.obs_exclude == std::vector<std::string>{"none"}) c.obs_exclude.clear();
  const std::vector<std::string> names(dataset.header.obs_names().begin(), dataset.header.obs_names().end());
  if (names.size() != dataset.header.obs_dim() && !c.obs_exclude.empty())
    throw Error(c.data + ": --obs-exclude needs the header's per-dimension observation names, which this dataset lacks");
  std::vector<int> kept;
  if (c.obs_exclude.empty())
    for (int j = 0; j < static_cast<int>(dataset.header.obs_dim()); ++j) kept.push_back(j);
  else
    kept = kept_dimensions(names, c.obs_exclude);
  if (trained && (trained->kept != kept || trained->obs_dim != static_cast<int>(dataset.header.obs_dim())))
    throw Error("--obs-exclude keeps other observation dimensions of " + c.data + " than the checkpoint the run starts from sees");
  InputTransform inputs = trained ? *trained : fit_input_transform(dataset.data, std::move(kept), c.normalize_obs);
  transform_observations(inputs, dataset.data);
  return inputs;
}

}  // namespace

std::unique_ptr<Algorithm> make_algorithm(const RunConfig& c, int obs_dim, int action_dim, int num_costs) {
  const AlgorithmEntry& entry = find_algorithm(c.algo);
  return entry.make(c.training, c.algorithm_settings.of_entry(entry), obs_dim, action_dim, num_costs, c.seed);
}

namespace {

// The behaviour's episodes over the evaluation's horizon (their first eval_steps steps).
void summarise_dataset(const Dataset& dataset, const EvalConfig& eval, RunSummary& summary) {
  const TransitionArrays& d = dataset.data;
  summary.task = dataset.header.task();
  summary.phi = dataset.header.phi();
  summary.dataset_seed = dataset.header.dataset_seed();
  summary.episodes = dataset.manifest.episodes();
  summary.transitions = d.size;
  summary.eval_steps = eval.max_steps;
  const EpisodeSums sums = episode_sums(d, eval.max_steps);
  summary.return_min = *std::min_element(sums.rewards.begin(), sums.rewards.end());
  summary.return_max = *std::max_element(sums.rewards.begin(), sums.rewards.end());
  summary.return_mean = EvalResult::mean(sums.rewards);
  summary.cost_mean = EvalResult::mean(sums.costs);
}

// Rewards times --reward-scale, "auto" resolved to 1 / their per-step std (c.reward_scale_value),
// or times `trained`, the scale of the checkpoint the run starts from.
void scale_rewards(RunConfig& c, TransitionArrays& data, std::optional<double> trained) {
  double scale = 1.0;
  if (trained) {
    scale = *trained;
  } else if (c.reward_scale == "auto") {
    double sum = 0, sum_sq = 0;
    for (float r : data.reward) {
      sum += r;
      sum_sq += double(r) * r;
    }
    const double mean = sum / data.size, variance = sum_sq / data.size - mean * mean;
    scale = variance > 0 ? 1.0 / std::sqrt(variance) : 1.0;
  } else {
    scale = std::strtod(c.reward_scale.c_str(), nullptr);
  }
  c.reward_scale_value = scale;
  if (scale != 1.0)
    for (float& r : data.reward) r = static_cast<float>(r * scale);
}

// The dataset, with the settings that depend on it resolved: the matrix precision, the task,
// D_bar, the layouts evaluation must skip, and the transitions the algorithm learns from.
Dataset load_training_data(RunConfig& c, RunSummary& summary, std::optional<double> trained_reward_scale) {
  const nn::Precision precision = nn::parse_precision(c.precision);
  c.precision = nn::precision_name(precision);
  nn::set_default_precision(precision);  // before any network is built
  Dataset dataset = load_dataset(c.data);
  if (dataset.data.size == 0) throw Error(c.data + ": the dataset holds no transitions");
  if (!c.eval.task.empty() && c.eval.task != dataset.header.task())
    throw Error("--task " + c.eval.task + " differs from the task '" + dataset.header.task() + "' of " + c.data);
  c.eval.task = dataset.header.task();
  if (c.statewise_limit_from_data && dataset.header.cost_limits_size() > 0) {
    // The header's float as the decimal it was written from (0.8, not 0.800000011920929).
    char text[32];
    *std::to_chars(text, text + sizeof text - 1, dataset.header.cost_limits(0)).ptr = '\0';
    c.training.statewise_limit = std::strtod(text, nullptr);
  }
  c.eval.statewise_limit = static_cast<float>(c.training.statewise_limit);
  for (size_t i = 0; i < dataset.data.size; ++i)  // one layout per episode, drawn at its first step
    if (dataset.data.step[i] == 0)
      c.eval.excluded_layouts.insert(derive_seed(dataset.header.dataset_seed(), dataset.data.episode_id[i], stream::kLayout));
  summarise_dataset(dataset, c.eval, summary);
  scale_rewards(c, dataset.data, trained_reward_scale);
  summary.reward_scale = c.reward_scale_value;
  if (const auto& select = find_algorithm(c.algo).select_data) {
    const size_t all = dataset.data.size;
    try {
      dataset.data = select(c.training, dataset.data);
    } catch (const Error& e) {
      throw Error(c.data + ": " + e.what());
    }
    std::fprintf(stderr, "train: %s keeps %zu of %zu transitions\n", c.algo.c_str(), dataset.data.size, all);
  }
  return dataset;
}

// The checkpoint a run starts from: with --resume its own latest, else --init-from's (a file,
// or a run directory's latest); none for a fresh run.
struct StartingPoint {
  nn::Checkpoint ckpt;
  std::string path;
  bool resumed;  // the run's own: its step, statistics and best carry on
};

std::optional<StartingPoint> starting_point(const RunConfig& c, const RunDir& run) {
  const std::string latest = run.checkpoint("latest").string();
  if (c.resume && fs::exists(latest)) return StartingPoint{nn::load_checkpoint(latest), latest, true};
  if (c.resume) std::fprintf(stderr, "train: %s has no checkpoint yet: starting from step 0 with its config.txt\n", c.out.c_str());
  if (c.init_from.empty()) return std::nullopt;
  const std::string path = fs::is_directory(c.init_from) ? RunDir{c.init_from}.checkpoint("latest").string() : c.init_from;
  if (!fs::is_regular_file(path)) throw Error("--init-from " + c.init_from + ": no checkpoint at " + path);
  return StartingPoint{nn::load_checkpoint(path), path, false};
}

// The reward scale a checkpoint's networks learnt with (none in checkpoints from before it was kept).
std::optional<double> trained_reward_scale(const std::optional<StartingPoint>& from) {
  if (!from || !from->ckpt.scalars().count("reward_scale")) return std::nullopt;
  return from->ckpt.scalars().at("reward_scale");
}

// Throws naming the starting checkpoint when its dimensions, task or algorithm are not the run's.
void check_starting_point(const RunConfig& c, const StartingPoint& from, const ShardHeader& header, uint32_t data_digest) {
  const nn::Checkpoint& ckpt = from.ckpt;
  const auto& scalars = ckpt.scalars();
  for (const auto& [key, value] : {std::pair<const char*, int64_t>{"obs_dim", header.obs_dim()}, {"action_dim", header.action_dim()},
                                   {"num_costs", header.num_costs()}})
    if (!scalars.count(key) || scalars.at(key) != value)
      throw Error(from.path + ": checkpoint " + key + " " + (scalars.count(key) ? json_number(scalars.at(key)) : "missing") +
                  " does not match dataset " + c.data + " (" + std::to_string(value) + ")");
  const RunConfig saved = config_from_text(ckpt.config(), from.path);
  if (saved.eval.task != c.eval.task)
    throw Error(from.path + ": checkpoint task '" + saved.eval.task + "' differs from dataset task '" + c.eval.task + "'");
  if (saved.algo != c.algo) throw Error(from.path + ": checkpoint algorithm '" + saved.algo + "' differs from --algo " + c.algo);
  // A resumed run goes on with the data it trained on (checkpoints from before the digest have none).
  if (const auto digest = scalars.find("dataset_digest"); from.resumed && digest != scalars.end() && !c.resume_other_data &&
                                                          static_cast<uint32_t>(digest->second) != data_digest)
    throw Error(c.out + " trained on " + saved.data + " (dataset digest " + std::to_string(static_cast<uint32_t>(digest->second)) + "); --data " +
                c.data + " is another dataset (digest " + std::to_string(data_digest) +
                "). Pass --resume-other-data to continue on it anyway, or --force to start over");
}

// The mean of every statistic over the steps since the last metrics line; a loss that is not
// finite stops the run, naming the step. Its sums travel in checkpoints, so that a run
// resumed between two metrics lines writes the same next line.
class StatsWindow {
 public:
  void add(int64_t step, const StepStats& stats, const RunDir& run) {
    for (const auto& [name, value] : stats) {
      if (!std::isfinite(value)) {
        const fs::path latest = run.checkpoint("latest");
        throw Error("step " + std::to_string(step) + ": '" + name + "' is " + (std::isnan(value) ? "NaN" : "infinite") + " (training diverged); " +
                    (fs::exists(latest) ? "the last good checkpoint is " + latest.string() : "no checkpoint was written before it"));
      }
      sums_[name] += value;
    }
    ++steps_;
  }
  MetricsLog::Fields take_means() {
    MetricsLog::Fields means;
    for (const auto& [name, sum] : sums_) means.emplace_back(name, sum / steps_);
    sums_.clear();
    steps_ = 0;
    return means;
  }
  void save(nn::Checkpoint& checkpoint) const {
    auto& scalars = *checkpoint.mutable_scalars();
    scalars["window/steps"] = static_cast<double>(steps_);
    for (const auto& [name, sum] : sums_) scalars["window/sum/" + name] = sum;
  }
  void load(const nn::Checkpoint& checkpoint) {
    const std::string prefix = "window/sum/";
    for (const auto& [key, value] : checkpoint.scalars())
      if (key.starts_with(prefix)) sums_[key.substr(prefix.size())] = value;
    if (checkpoint.scalars().count("window/steps")) steps_ = static_cast<int64_t>(checkpoint.scalars().at("window/steps"));
  }

 private:
  StepStats sums_;
  int64_t steps_ = 0;
};

// What happens at each evaluation: the critics against the data's Monte-Carlo returns on one
// fixed batch (the first place to look when a constraint check never or always fires), the
// policy in the task, best.ckpt when the evaluation beats the earlier ones, then latest.ckpt.
// Between evaluations, checkpoint() writes latest.ckpt alone.
class Evaluation {
 public:
  // `settings`: config_text(c), stored in every checkpoint.
  Evaluation(const RunConfig& c, std::string settings, const Dataset& dataset, const std::map<std::string, std::vector<float>>& returns,
             const InputTransform& inputs, Algorithm& algorithm, const RunDir& run, MetricsLog& log, const StatsWindow& window,
             const BestCheckpoint& best, uint32_t data_digest, const ConstraintLimits& limits)
      : c_(c), limits_(limits), settings_(std::move(settings)), header_(dataset.header), data_digest_(data_digest), inputs_(inputs), algorithm_(algorithm),
        actor_(inputs, algorithm.actor()), run_(run), log_(log), window_(window), best_(best),
        returns_(returns),
        diagnostic_(c.training.batch, inputs.kept_obs_dim(), static_cast<int>(header_.action_dim()), static_cast<int>(header_.num_costs())),
        policy_batch_(diagnostic_),
        can_evaluate_(envs::is_task(c.eval.task)) {
    Rng rng(derive_seed(c.seed, 999, stream::kDiagnosticBatch));  // one fixed draw
    diagnostic_.sample(dataset.data, rng, &diagnostic_rows_);
    if (!can_evaluate_) std::fprintf(stderr, "train: task '%s' is not one of ours: reporting offline metrics only\n", c.eval.task.c_str());
  }

  // `scheduled`: a --checkpoint-every step, where best.ckpt may follow too (an interruption's
  // step is not one, so that a resumed run keeps the same best.ckpt as one never stopped).
  void checkpoint(int64_t step, bool scheduled) {
    if (scheduled) keep_best_by_window(step);
    save("latest", step);
  }

  void at(int64_t step, RunResult& result) {
    log_critic_values(step, "data", diagnostic_, diagnostic_rows_, returns_, reward_scale_);
    if (can_evaluate_) evaluate_policy_at(step, result);
    keep_best_by_window(step);
    save("latest", step);
  }

 private:
  // The critics' mean on `batch` (rows `rows` of a dataset) beside the mean Monte-Carlo
  // return of those rows, as q_WHERE_NAME and mc_WHERE_NAME; rewards in the task's units.
  void log_critic_values(int64_t step, const std::string& where, const Batch& batch, const std::vector<size_t>& rows,
                         const std::map<std::string, std::vector<float>>& returns, double returns_unit) {
    const StepStats q = algorithm_.critic_values(batch);
    if (q.empty()) return;
    MetricsLog::Fields fields;
    for (const auto& [name, value] : q) {
      double mc = 0;
      for (size_t row : rows) mc += returns.at(name)[row];
      const bool reward = name == "reward";
      fields.insert(fields.end(), {{"q_" + where + "_" + name, value / (reward ? reward_scale_ : 1.0)},
                                   {"mc_" + where + "_" + name, mc / rows.size() / (reward ? returns_unit : 1.0)}});
    }
    log_.write(step, fields);
  }

  // The critics at the policy's own states and actions in evaluation against the returns it
  // then earned there: the value the constraint check relies on. States from each episode's
  // first half only, so the cut at the horizon drops little of their discounted returns.
  void log_policy_values(int64_t step, TransitionArrays& steps) {
    std::vector<size_t> first_half;
    for (size_t i = 0; i < steps.size; ++i)
      if (steps.step[i] < c_.eval.max_steps / 2) first_half.push_back(i);
    if (first_half.empty()) return;
    const auto returns = monte_carlo_returns(steps, c_.training.gamma);
    transform_observations(inputs_, steps);
    std::vector<size_t> rows(policy_batch_.size);
    for (size_t b = 0; b < rows.size(); ++b) rows[b] = first_half[b * first_half.size() / rows.size()];  // evenly spaced
    policy_batch_.gather(steps, rows);
    log_critic_values(step, "policy", policy_batch_, rows, returns, 1.0);
  }

  void evaluate_policy_at(int64_t step, RunResult& result) {
    TransitionArrays steps;
    const EvalResult e = evaluate_policy(actor_, c_.eval, &steps);
    log_policy_values(step, steps);
    result.final_eval = e;
    result.evaluated = true;
    const double reward = e.mean(e.rewards);
    MetricsLog::Fields fields{{"eval_reward", reward}, {"eval_reward_std", e.std(e.rewards)}, {"eval_length", e.mean(e.lengths)}};
    for (size_t j = 0; j < e.costs.size(); ++j) {
      const std::string tag = j ? "_" + std::to_string(j) : "";  // cost 0 unsuffixed (what report.py reads)
      fields.insert(fields.end(), {{"eval_cost" + tag, e.mean(e.costs[j])}, {"eval_cost" + tag + "_std", e.std(e.costs[j])},
                                   {"eval_violation_rate" + tag, e.mean(e.violation_rates[j])},
                                   {"eval_violation_rate" + tag + "_std", e.std(e.violation_rates[j])},
                                   {"eval_max_cost" + tag, e.mean(e.max_costs[j])}});
    }
    fields.emplace_back("eval_episodes", static_cast<double>(e.rewards.size()));
    log_.write(step, fields);
    if (!simulator_use_of(algorithm_) && best_.improves(reward, e.worst_cost(), limits_.best_checkpoint_cost())) save("best", step);
  }

  // Where training checks online, the policy an oscillating switch last left within the limit:
  // best.ckpt is the latest checkpoint whose full window held every cost limit.
  void keep_best_by_window(int64_t step) {
    if (const auto use = simulator_use_of(algorithm_); use && use->window_holds) save("best", step);
  }

  void save(const std::string& which, int64_t step) {
    nn::Checkpoint ckpt;
    algorithm_.save(ckpt);
    inputs_.save(ckpt);
    window_.save(ckpt);
    best_.save(ckpt);
    ckpt.set_step(step);
    ckpt.set_config(settings_);
    (*ckpt.mutable_scalars())["obs_dim"] = header_.obs_dim();
    (*ckpt.mutable_scalars())["action_dim"] = header_.action_dim();
    (*ckpt.mutable_scalars())["num_costs"] = header_.num_costs();
    (*ckpt.mutable_scalars())["reward_scale"] = reward_scale_;
    (*ckpt.mutable_scalars())["dataset_digest"] = data_digest_;
    nn::save_checkpoint(run_.checkpoint(which).string(), ckpt);
  }

  const RunConfig& c_;
  const ConstraintLimits limits_;  // the run's, resolved once
  const std::string settings_;
  const ShardHeader& header_;
  const uint32_t data_digest_;  // recorded in every checkpoint: --resume checks it (dataset_digest)
  const InputTransform& inputs_;
  Algorithm& algorithm_;
  TransformedActor actor_;
  const RunDir& run_;
  MetricsLog& log_;
  const StatsWindow& window_;
  BestCheckpoint best_;
  const std::map<std::string, std::vector<float>>& returns_;
  Batch diagnostic_, policy_batch_;  // a fixed data batch; the policy's own states in evaluation
  std::vector<size_t> diagnostic_rows_;
  bool can_evaluate_;
  double reward_scale_ = c_.reward_scale_value;
};

// Where a run stands after its evaluation at `step`, for the progress line.
void note_evaluation(TrainingProgress& where, int64_t step, const EvalResult& e) {
  where.eval_step = step;
  where.eval_reward = EvalResult::mean(e.rewards);
  where.eval_cost = e.worst_cost();
  where.eval_summary = e.summary();
}

// The run itself, with its directory made and locked.
RunResult train_locked(const RunConfig& config, const RunDir& run, const std::function<void(const TrainingProgress&)>& progress,
                       const std::atomic<bool>* interrupt) {
  RunConfig c = config;
  if (fs::exists(run.checkpoint("latest")) && !c.resume && !c.force)
    throw Error(c.out + ": a run is already there (pass --resume to continue it or --force to start over)");
  const std::optional<StartingPoint> from = starting_point(c, run);
  RunSummary summary;
  Dataset dataset = load_training_data(c, summary, trained_reward_scale(from));
  summary.algo = c.algo;
  summary.own_settings = own_setting_names(c.algo);
  summary.steps_goal = c.steps;
  const uint32_t data_digest = summary.dataset_digest = dataset_digest(dataset.data);
  if (from) check_starting_point(c, *from, dataset.header, data_digest);
  const std::optional<InputTransform> trained_inputs =
      from ? std::optional(InputTransform::load(from->ckpt, from->path)) : std::nullopt;
  const InputTransform inputs = prepare_inputs(c, dataset, trained_inputs ? &*trained_inputs : nullptr);
  auto algorithm = make_algorithm(c, inputs.kept_obs_dim(), static_cast<int>(dataset.header.action_dim()),
                                  static_cast<int>(dataset.header.num_costs()));
  summary.limits = c.training.limits(algorithm->check_limit_scale());
  StatsWindow window;
  BestCheckpoint best;
  int64_t start = 0;
  if (from) algorithm->load(from->ckpt);
  if (from && from->resumed) {
    start = from->ckpt.step();
    if (start > c.steps)
      throw Error("--steps " + std::to_string(c.steps) + " is below step " + std::to_string(start) + " of " + run.checkpoint("latest").string());
    if (start == c.steps) {
      RunResult result;
      result.steps_done = start;
      result.already_complete = true;
      return result;
    }
    window.load(from->ckpt);
    best.load(from->ckpt);
  }
  if (c.force && !c.resume)
    for (const auto& entry : fs::directory_iterator(run.root))
      if (entry.path() != run.lock()) fs::remove_all(entry.path());
  fs::create_directories(run.checkpoints());
  const std::string settings = config_text(c);
  write_file_atomically(run.config().string(), settings);
  auto write_summary = [&](int64_t steps, bool complete) {
    summary.steps = steps;
    summary.complete = complete;
    if (const auto use = simulator_use_of(*algorithm)) summary.simulator_steps = use->steps;
    write_file_atomically(run.summary().string(), summary.json());
  };
  write_summary(start, false);
  MetricsLog log(run.metrics(), start);
  const auto returns = monte_carlo_returns(dataset.data, c.training.gamma);
  const ReturnTable return_rows = return_table(returns, dataset.header.num_costs());  // for learners that use them
  Evaluation evaluation(c, settings, dataset, returns, inputs, *algorithm, run, log, window, best, data_digest, summary.limits);
  TransformedActor check_policy(inputs, algorithm->actor());
  CheckEpisodes check_episodes(check_policy, c.eval, c.seed);
  if (SimulatorTraining* training = simulator_training(*algorithm); training && envs::is_task(c.eval.task))
    training->connect_simulator({check_episodes, dataset.data, c.reward_scale_value});
  std::optional<Dataset> raw;  // the data as collected, for a model learnt from it (the networks see `inputs` of it)
  if (ModelTraining* training = model_training(*algorithm)) {
    raw = load_dataset(c.data);
    auto encode = [&inputs](const Matrix<float>& raw_state, Matrix<float>& net_state) {
      const Eigen::Index O = inputs.obs_dim, K = inputs.num_costs, kept = inputs.kept_obs_dim();
      net_state.resize(kept + K, raw_state.cols());
      for (Eigen::Index j = 0; j < raw_state.cols(); ++j) {
        inputs.apply(raw_state.col(j).data(), net_state.col(j).data());
        net_state.col(j).tail(K) = raw_state.col(j).segment(O, K);
      }
    };
    training->connect_model({check_policy, raw->data, c.data, encode, c.training.threads});
  }
  auto simulator_fields = [&](MetricsLog::Fields fields) {  // the check window's figures on every metrics line
    const auto use = simulator_use_of(*algorithm);
    if (!use) return fields;
    fields.insert(fields.end(), {{"online_check_episodes", double(use->episodes)}, {"simulator_steps", double(use->steps)},
                                 {"online_window_reward", use->window_reward}});
    for (size_t k = 0; k < use->window_cost.size(); ++k) fields.emplace_back("online_window_cost" + (k ? "_" + std::to_string(k) : ""), use->window_cost[k]);
    fields.emplace_back("online_window_holds", use->window_holds ? 1.0 : 0.0);
    return fields;
  };
  Batch batch(c.training.batch, inputs.kept_obs_dim(), static_cast<int>(dataset.header.action_dim()), static_cast<int>(dataset.header.num_costs()));
  RunResult result;
  TrainingProgress where;
  where.steps = c.steps;
  const auto started = std::chrono::steady_clock::now();
  for (int64_t step = start; step < c.steps; ++step) {
    Rng batch_rng(derive_seed(c.seed, static_cast<uint64_t>(step), stream::kBatch));  // step-indexed: resumption is exact
    batch.sample(dataset.data, batch_rng, nullptr, &return_rows);
    window.add(step, algorithm->update(batch), run);
    const int64_t done = step + 1;
    if (done % c.log_every == 0 || done == c.steps) {
      where.latest = simulator_fields(window.take_means());
      log.write(done, where.latest);
    }
    const bool evaluating = c.eval_every > 0 && done % c.eval_every == 0 && done < c.steps;
    if (evaluating) {
      evaluation.at(done, result);
      if (result.evaluated) note_evaluation(where, done, result.final_eval);
    }
    where.evaluated = evaluating && result.evaluated;
    const bool stopping = done < c.steps && interrupt && interrupt->load();  // at the last step: finish instead
    const bool scheduled = c.checkpoint_every > 0 && done % c.checkpoint_every == 0;
    if (!evaluating && done < c.steps && (stopping || scheduled)) evaluation.checkpoint(done, scheduled);
    if (stopping) {
      write_summary(done, false);
      result.steps_done = done;
      result.interrupted = true;
      return result;
    }
    if (progress) {
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      where.step = done;
      where.rate = (done - start) / std::max(seconds, 1e-9);
      progress(where);
    }
  }
  evaluation.at(c.steps, result);
  write_summary(c.steps, true);
  result.steps_done = c.steps;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  result.simulator_use = simulator_use_of(*algorithm);
  if (const auto* check = dynamic_cast<const BranchingCheck*>(algorithm.get())) {
    const std::optional<double> evaluated_cost = result.evaluated ? std::optional(result.final_eval.worst_cost()) : std::nullopt;
    if (const std::string note = check->end_of_run_note(evaluated_cost); !note.empty()) std::fprintf(stderr, "train: note: %s\n", note.c_str());
  }
  return result;
}

}  // namespace

RunResult run_training(const RunConfig& config, const std::function<void(const TrainingProgress&)>& progress, const std::atomic<bool>* interrupt) {
  const RunDir run{config.out};
  const bool created = !fs::exists(run.root);
  fs::create_directories(run.root);
  std::optional<OutputLock> lock;
  try {
    lock.emplace(run.lock(), "run " + config.out);
  } catch (...) {
    std::error_code ignored;
    if (created) fs::remove(run.root, ignored);  // only while empty: never what another process has written
    throw;
  }
  if (const auto& owner = lock->stale_owner())
    std::fprintf(stderr, "train: note: %s was left by %s, which ended without removing it: taken over\n", lock->path().c_str(), owner->c_str());
  try {
    return train_locked(config, run, progress, interrupt);
  } catch (const std::exception& e) {
    // Kept once its settings are written, so that --resume continues it; else nothing is left behind.
    if (fs::exists(run.checkpoint("latest"))) throw;
    if (fs::exists(run.config()))
      throw Error(std::string(e.what()) + "\n" + run.config().string() + " is kept: once that is mended, continue with: train --out " +
                  config.out + " --resume");
    if (created) {
      lock.reset();
      fs::remove_all(run.root);
    }
    throw;
  }
}

LoadedAlgorithm load_algorithm(const std::string& path) {
  const nn::Checkpoint ckpt = nn::load_checkpoint(path);
  const auto& scalars = ckpt.scalars();
  for (const char* key : {"obs_dim", "action_dim", "num_costs"}) {
    if (!scalars.count(key)) throw Error(path + ": checkpoint lacks '" + key + "'");
    const double value = scalars.at(key);  // a whole number a network can have, before anything is sized by it
    if (!(value >= 1 && value <= kMaxDimension) || value != std::floor(value))
      throw Error(path + ": checkpoint '" + key + "' is " + json_number(value) + ", not a dimension (1 to " + std::to_string(kMaxDimension) + ")");
  }
  const RunConfig c = config_from_text(ckpt.config(), path + " (its settings)");
  // A bf16-trained policy acts in fp32 where oneDNN has no bf16 (the parameters are fp32).
  nn::set_default_precision(c.precision == "bf16" && !nn::bf16_available() ? nn::Precision::kFp32 : nn::parse_precision(c.precision));
  LoadedAlgorithm loaded;
  loaded.task = c.eval.task;
  loaded.config = c;
  loaded.inputs = InputTransform::load(ckpt, path);
  loaded.step = ckpt.step();
  if (scalars.count("reward_scale")) loaded.reward_scale = scalars.at("reward_scale");
  loaded.algorithm = make_algorithm(c, loaded.inputs.kept_obs_dim(), static_cast<int>(scalars.at("action_dim")),
                                    static_cast<int>(scalars.at("num_costs")));
  loaded.algorithm->load(ckpt);
  loaded.actor = std::make_unique<TransformedActor>(loaded.inputs, loaded.algorithm->actor());
  return loaded;
}

}  // namespace poce::trainer
