#include "trainer/run.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "envs/task.h"
#include "shared/dataset.h"
#include "shared/error.h"
#include "trainer/bc.h"
#include "trainer/ccrr.h"
#include "trainer/cpq.h"
#include "trainer/nn/matmul.h"

#include <charconv>
#include <cstdlib>

namespace poce::trainer {
namespace fs = std::filesystem;

namespace {

std::string json_number(double x) {
  if (!std::isfinite(x)) return "null";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

// Resolves --obs-exclude against the dataset's names, fits the normalisation on the training
// data, and rewrites its observations in place to what the networks see.
InputTransform prepare_inputs(RunConfig& c, Dataset& dataset) {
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
  InputTransform inputs = fit_input_transform(dataset.data, std::move(kept), c.normalize_obs);
  transform_observations(inputs, dataset.data);
  return inputs;
}

bool is_our_task(const std::string& name) {
  for (const auto& n : envs::task_names())
    if (n == name) return true;
  return false;
}

}  // namespace

std::map<std::string, std::vector<float>> monte_carlo_returns(const TransitionArrays& d, double gamma) {
  std::map<std::string, std::vector<float>> out;
  auto backwards = [&](const std::string& name, auto value, double discount) {
    std::vector<float>& g = out[name];
    g.assign(d.size, 0.0f);
    double running = 0;
    for (size_t i = d.size; i-- > 0;) {
      if (d.terminal[i] || d.timeout[i]) running = 0;
      running = value(i) + discount * running;
      g[i] = static_cast<float>(running);
    }
  };
  backwards("reward", [&](size_t i) { return d.reward[i]; }, gamma);
  for (size_t k = 0; k < d.num_costs; ++k) {
    backwards("cumulative_" + std::to_string(k), [&](size_t i) { return d.cost[i * d.num_costs + k]; }, gamma);
    backwards("increment_" + std::to_string(k), [&](size_t i) { return d.cost_increment[i * d.num_costs + k]; }, 1.0);
  }
  return out;
}

TransitionArrays episodes_within_limits(const TransitionArrays& d, double cost_limit, double statewise_limit) {
  TransitionArrays kept;
  kept.obs_dim = d.obs_dim;
  kept.action_dim = d.action_dim;
  kept.num_costs = d.num_costs;
  const size_t k = d.num_costs;
  auto copy_rows = [&](size_t begin, size_t end) {
    auto span = [&](const auto& v, auto& out, size_t width) { out.insert(out.end(), v.begin() + begin * width, v.begin() + end * width); };
    span(d.obs, kept.obs, d.obs_dim);
    span(d.next_obs, kept.next_obs, d.obs_dim);
    span(d.action, kept.action, d.action_dim);
    for (auto [from, to] : {std::pair{&d.max_cost, &kept.max_cost}, {&d.cost, &kept.cost}, {&d.cost_increment, &kept.cost_increment},
                            {&d.next_max_cost, &kept.next_max_cost}})
      span(*from, *to, k);
    span(d.reward, kept.reward, 1);
    span(d.terminal, kept.terminal, 1);
    span(d.timeout, kept.timeout, 1);
    span(d.episode_id, kept.episode_id, 1);
    span(d.step, kept.step, 1);
    kept.size += end - begin;
  };
  size_t start = 0;
  std::vector<double> sum(k, 0.0), worst(k, 0.0);
  for (size_t i = 0; i < d.size; ++i) {
    for (size_t j = 0; j < k; ++j) {
      sum[j] += d.cost[i * k + j];
      worst[j] = std::max<double>(worst[j], d.cost[i * k + j]);
    }
    if (!(d.terminal[i] || d.timeout[i]) && i + 1 < d.size) continue;
    bool within = true;
    for (size_t j = 0; j < k; ++j) within = within && sum[j] <= cost_limit && worst[j] <= statewise_limit;
    if (within) copy_rows(start, i + 1);
    start = i + 1;
    std::fill(sum.begin(), sum.end(), 0.0);
    std::fill(worst.begin(), worst.end(), 0.0);
  }
  return kept;
}

std::unique_ptr<Algorithm> make_algorithm(const RunConfig& c, int obs_dim, int action_dim, int num_costs) {
  if (c.algo == "poce") return std::make_unique<Poce>(c.poce, obs_dim, action_dim, num_costs, c.seed);
  if (c.algo == "bcq-lag") return std::make_unique<BcqLag>(c.poce, c.bcq, obs_dim, action_dim, num_costs, c.seed);
  if (c.algo == "cpq-lag") return std::make_unique<CpqLag>(c.poce, CpqConfig{}, obs_dim, action_dim, num_costs, c.seed);
  if (c.algo == "ccrr") return std::make_unique<Ccrr>(c.poce, c.ccrr, obs_dim, action_dim, num_costs, c.seed);
  if (c.algo == "bc" || c.algo == "bc-safe")
    return std::make_unique<BehaviourCloning>(c.poce.hidden, c.bc_lr, c.bc_loss, c.poce.action_target_limit, c.poce.batch, obs_dim,
                                              action_dim, num_costs, c.seed);
  throw Error("--algo: unknown algorithm '" + c.algo + "' (known: poce, bcq-lag, ccrr, cpq-lag, bc, bc-safe)");
}

RunResult run_training(const RunConfig& config_in, const std::function<void(int64_t, double)>& progress) {
  RunConfig c = config_in;
  const nn::Precision precision = nn::parse_precision(c.precision);
  c.precision = nn::precision_name(precision);
  nn::set_default_precision(precision);  // before any network is built
  Dataset dataset = load_dataset(c.data);
  if (dataset.data.size == 0) throw Error(c.data + ": the dataset holds no transitions");
  if (!c.eval.task.empty() && c.eval.task != dataset.header.task())
    throw Error("--task " + c.eval.task + " differs from the task '" + dataset.header.task() + "' of " + c.data);
  if (c.statewise_limit_from_data && dataset.header.cost_limits_size() > 0) {
    // The header's float as the decimal it was written from (0.8, not 0.800000011920929).
    char text[32];
    *std::to_chars(text, text + sizeof text - 1, dataset.header.cost_limits(0)).ptr = '\0';
    c.poce.statewise_limit = std::strtod(text, nullptr);
  }
  if (c.algo == "bc-safe") {
    const size_t all = dataset.data.size;
    dataset.data = episodes_within_limits(dataset.data, c.poce.cost_limit, c.poce.statewise_limit);
    if (dataset.data.size == 0)
      throw Error(c.data + ": no episode is within --cost-limit and --statewise-limit, nothing for bc-safe to clone");
    std::fprintf(stderr, "train: bc-safe keeps %zu of %zu transitions (episodes within the limits)\n", dataset.data.size, all);
  }
  const int od = static_cast<int>(dataset.header.obs_dim()), ad = static_cast<int>(dataset.header.action_dim()),
            k = static_cast<int>(dataset.header.num_costs());
  c.eval.task = dataset.header.task();
  c.eval.statewise_limit = static_cast<float>(c.poce.statewise_limit);
  for (size_t i = 0; i < dataset.data.size; ++i)  // one layout per episode, drawn at its first step
    if (dataset.data.step[i] == 0)
      c.eval.excluded_layouts.insert(derive_seed(dataset.header.dataset_seed(), dataset.data.episode_id[i], 0));
  const InputTransform inputs = prepare_inputs(c, dataset);
  const fs::path run(c.out), checkpoints = run / "checkpoints";
  const std::string latest = (checkpoints / "latest.ckpt").string(), best = (checkpoints / "best.ckpt").string();
  if (fs::exists(latest) && !c.resume && !c.force)
    throw Error(c.out + ": a run is already there (pass --resume to continue it or --force to start over)");
  if (c.force && !c.resume) fs::remove_all(run);
  fs::create_directories(checkpoints);

  auto algorithm = make_algorithm(c, inputs.kept_obs_dim(), ad, k);
  TransformedActor actor(inputs, algorithm->actor());
  int64_t start = 0;
  if (c.resume && fs::exists(latest)) {
    const nn::Checkpoint ckpt = nn::load_checkpoint(latest);
    const auto scalars = ckpt.scalars();
    for (const auto& [key, value] : {std::pair{"obs_dim", od}, {"action_dim", ad}, {"num_costs", k}})
      if (!scalars.count(key) || scalars.at(key) != value)
        throw Error(latest + ": checkpoint " + key + " " + (scalars.count(key) ? json_number(scalars.at(key)) : "missing") +
                    " does not match dataset " + c.data + " (" + std::to_string(value) + ")");
    const RunConfig saved = config_from_text(ckpt.config(), latest);
    if (saved.eval.task != c.eval.task)
      throw Error(latest + ": checkpoint task '" + saved.eval.task + "' differs from dataset task '" + c.eval.task + "'");
    if (saved.algo != c.algo) throw Error(latest + ": checkpoint algorithm '" + saved.algo + "' differs from --algo " + c.algo);
    algorithm->load(ckpt);
    start = ckpt.step();
  }
  write_file_atomically((run / "config.txt").string(), config_text(c));

  std::ofstream metrics(run / "metrics.jsonl", std::ios::app);
  const bool can_evaluate = is_our_task(c.eval.task);
  if (!can_evaluate)
    std::fprintf(stderr, "train: task '%s' is not one of ours: reporting offline metrics only\n", c.eval.task.c_str());

  auto save = [&](const std::string& path, int64_t step) {
    nn::Checkpoint ckpt;
    algorithm->save(ckpt);
    inputs.save(ckpt);
    ckpt.set_step(step);
    ckpt.set_config(config_text(c));
    (*ckpt.mutable_scalars())["obs_dim"] = od;
    (*ckpt.mutable_scalars())["action_dim"] = ad;
    (*ckpt.mutable_scalars())["num_costs"] = k;
    nn::save_checkpoint(path, ckpt);
  };
  // Best by the paper's rule: within the cost limit, the highest reward; before any run is
  // within it, the lowest cost.
  double best_reward = -INFINITY, best_cost = INFINITY;
  bool best_safe = false;
  RunResult result;
  // Critic values against the data's Monte-Carlo returns, on one fixed batch: the first
  // place to look when a constraint check never or always fires.
  const auto returns = monte_carlo_returns(dataset.data, c.poce.gamma);
  Batch diagnostic(c.poce.batch, inputs.kept_obs_dim(), ad, k);
  std::vector<size_t> diagnostic_rows;
  Rng diagnostic_rng(derive_seed(c.seed, 999, 9));
  diagnostic.sample(dataset.data, diagnostic_rng, &diagnostic_rows);
  auto evaluate_now = [&](int64_t step) {
    save(latest, step);
    const StepStats q = algorithm->critic_values(diagnostic);
    if (!q.empty()) {
      metrics << "{\"step\": " << step;
      for (const auto& [name, value] : q) {
        double mc = 0;
        for (size_t row : diagnostic_rows) mc += returns.at(name)[row];
        metrics << ", \"q_data_" << name << "\": " << json_number(value) << ", \"mc_data_" << name
                << "\": " << json_number(mc / diagnostic_rows.size());
      }
      metrics << "}\n" << std::flush;
    }
    if (!can_evaluate) return;
    const EvalResult e = evaluate_policy(actor, c.eval);
    result.final_eval = e;
    result.evaluated = true;
    const double reward = e.mean(e.rewards);
    metrics << "{\"step\": " << step << ", \"eval_reward\": " << json_number(reward) << ", \"eval_reward_std\": "
            << json_number(e.std(e.rewards)) << ", \"eval_length\": " << json_number(e.mean(e.lengths));
    // Cost 0 unsuffixed (what report.py reads), the others as eval_cost_K.
    double cost = 0;
    for (int j = 0; j < k; ++j) {
      const std::string tag = j ? "_" + std::to_string(j) : "";
      cost = std::max(cost, e.mean(e.costs[j]));
      metrics << ", \"eval_cost" << tag << "\": " << json_number(e.mean(e.costs[j])) << ", \"eval_cost" << tag
              << "_std\": " << json_number(e.std(e.costs[j])) << ", \"eval_violation_rate" << tag
              << "\": " << json_number(e.mean(e.violation_rates[j])) << ", \"eval_violation_rate" << tag
              << "_std\": " << json_number(e.std(e.violation_rates[j])) << ", \"eval_max_cost" << tag
              << "\": " << json_number(e.mean(e.max_costs[j]));
    }
    metrics << ", \"eval_episodes\": " << e.rewards.size() << "}\n" << std::flush;
    const bool safe = cost <= c.poce.cost_limit;  // every cost within the limit
    const bool better = safe ? (!best_safe || reward > best_reward) : (!best_safe && cost < best_cost);
    if (better) {
      best_safe = safe;
      best_reward = reward;
      best_cost = cost;
      save(best, step);
    }
  };

  Batch batch(c.poce.batch, inputs.kept_obs_dim(), ad, k);
  StepStats sums;
  int64_t logged = 0;
  std::vector<int64_t> branch_counts(3, 0), run_branch_counts(3, 0);
  const auto started = std::chrono::steady_clock::now();
  for (int64_t step = start; step < c.steps; ++step) {
    Rng batch_rng(derive_seed(c.seed, static_cast<uint64_t>(step), 7));  // step-indexed: resumption is exact
    batch.sample(dataset.data, batch_rng);
    const StepStats stats = algorithm->update(batch);
    for (const auto& [name, value] : stats) {
      if (!std::isfinite(value))
        throw Error("step " + std::to_string(step) + ": '" + name + "' is " + (std::isnan(value) ? "NaN" : "infinite") +
                    " (training diverged); the last good checkpoint is " + latest);
      sums[name] += value;
    }
    if (stats.count("branch")) {
      ++branch_counts[static_cast<int>(stats.at("branch"))];
      ++run_branch_counts[static_cast<int>(stats.at("branch"))];
    }
    ++logged;
    if ((step + 1) % c.log_every == 0 || step + 1 == c.steps) {
      metrics << "{\"step\": " << step + 1;
      for (const auto& [name, value] : sums) {
        if (name == "branch") continue;
        metrics << ", \"" << name << "\": " << json_number(value / logged);
      }
      if (stats.count("branch"))
        metrics << ", \"branch_reward\": " << json_number(double(branch_counts[0]) / logged) << ", \"branch_cumulative_cost\": "
                << json_number(double(branch_counts[1]) / logged) << ", \"branch_increment_cost\": "
                << json_number(double(branch_counts[2]) / logged);
      metrics << "}\n" << std::flush;
      sums.clear();
      logged = 0;
      std::fill(branch_counts.begin(), branch_counts.end(), 0);
    }
    if (c.eval_every > 0 && (step + 1) % c.eval_every == 0 && step + 1 < c.steps) evaluate_now(step + 1);
    if (progress) {
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      progress(step + 1, (step + 1 - start) / std::max(seconds, 1e-9));
    }
  }
  evaluate_now(c.steps);
  result.steps_done = c.steps;
  const int64_t total = run_branch_counts[0] + run_branch_counts[1] + run_branch_counts[2];
  if (total > 0 && (run_branch_counts[0] == 0 || run_branch_counts[0] == total))
    std::fprintf(stderr,
                 "train: warning: the reward branch ran in %s of %lld steps: the constraint check looks miscalibrated "
                 "(see --check-aggregation, --per-step-threshold, --crpo-tolerance)\n",
                 run_branch_counts[0] ? "all" : "none", static_cast<long long>(total));
  return result;
}

LoadedAlgorithm load_algorithm(const std::string& path) {
  const nn::Checkpoint ckpt = nn::load_checkpoint(path);
  const auto& scalars = ckpt.scalars();
  for (const char* key : {"obs_dim", "action_dim", "num_costs"})
    if (!scalars.count(key)) throw Error(path + ": checkpoint lacks '" + key + "'");
  const RunConfig c = config_from_text(ckpt.config(), path + " (its settings)");
  nn::set_default_precision(nn::parse_precision(c.precision));
  InputTransform inputs = InputTransform::load(ckpt, path);
  LoadedAlgorithm loaded;
  loaded.task = c.eval.task;
  loaded.step = ckpt.step();
  loaded.algorithm = make_algorithm(c, inputs.kept_obs_dim(), static_cast<int>(scalars.at("action_dim")),
                                    static_cast<int>(scalars.at("num_costs")));
  loaded.algorithm->load(ckpt);
  loaded.actor = std::make_unique<TransformedActor>(std::move(inputs), loaded.algorithm->actor());
  return loaded;
}

}  // namespace poce::trainer
