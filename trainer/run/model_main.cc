// model: fits the dynamics model of issue 36 on a dataset and validates it before any use: on
// held-out episodes, the H-step discounted cost it predicts by rolling the recorded actions
// open-loop, against the truth and against a plain regression of that cost-to-go on (s, M, a).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <array>
#include <map>
#include <numeric>
#include <optional>

#include "shared/cli.h"
#include "shared/dataset.h"
#include "shared/error.h"
#include "trainer/algorithms/dynamics_model.h"
#include "nn/losses.h"
#include "trainer/run/inputs.h"
#include "trainer/run/run.h"
#include "trainer/run/run_dir.h"

namespace {

using poce::Rng;
using poce::TransitionArrays;
using poce::trainer::DynamicsModel;
using poce::trainer::Matrix;

// The discounted cost over the next `horizon` steps of each transition, cut at its episode's end.
std::vector<double> cost_to_go(const TransitionArrays& d, int horizon, double gamma) {
  std::vector<double> g(d.size, 0.0);
  for (size_t i = 0; i < d.size; ++i) {
    double discount = 1;
    for (size_t j = i; j < d.size && j < i + static_cast<size_t>(horizon); ++j) {
      g[i] += discount * d.cost[j * d.num_costs];
      discount *= gamma;
      if (d.terminal[j] || d.timeout[j]) break;
    }
  }
  return g;
}

// The plain reference: an MLP regressing the H-step cost-to-go on standardised (s, M, a),
// trained by MSE on the episodes the model trains on, kept at its best held-out epoch.
class CostToGoRegression {
 public:
  CostToGoRegression(const TransitionArrays& d, const std::vector<double>& target, std::vector<int> hidden, int epochs, uint64_t seed)
      : net_(sizes(d, std::move(hidden))), rng_(seed) {
    net_.init(rng_);
    poce::nn::Adam<float> adam(1e-3, net_.params().size());
    poce::trainer::model_inputs(d, x_all_);
    std::vector<size_t> train, held;
    for (size_t i = 0; i < d.size; ++i) (d.episode_id[i] % 10 ? train : held).push_back(i);
    mean_ = x_all_.rowwise().mean();
    std_ = ((x_all_.colwise() - mean_).array().square().rowwise().mean().sqrt()).matrix().unaryExpr([](float s) { return s > 1e-6f ? s : 1.0f; });
    const int B = 256;
    auto ws = net_.workspace(B);
    Matrix<float> x(x_all_.rows(), B), y(1, B), grad;
    auto held_error = [&] {  // in batches of B, the last one padded with its first column
      double sum = 0;
      for (size_t start = 0; start < held.size(); start += B) {
        const size_t n = std::min<size_t>(B, held.size() - start);
        for (int j = 0; j < B; ++j)
          x.col(j) = (x_all_.col(static_cast<Eigen::Index>(held[start + (static_cast<size_t>(j) < n ? j : 0)])) - mean_).cwiseQuotient(std_);
        const Matrix<float>& q = net_.forward(x, ws);
        for (size_t j = 0; j < n; ++j) sum += std::pow(q(0, static_cast<Eigen::Index>(j)) - target[held[start + j]], 2);
      }
      return sum / std::max<size_t>(held.size(), 1);
    };
    double best = std::numeric_limits<double>::infinity();
    poce::nn::Vector<float> best_params = net_.params();
    for (int e = 0; e < epochs; ++e) {
      for (size_t i = train.size() - 1; i > 0; --i) std::swap(train[i], train[rng_.below(i + 1)]);
      for (size_t start = 0; start + B <= train.size(); start += B) {
        for (int j = 0; j < B; ++j) {
          x.col(j) = (x_all_.col(static_cast<Eigen::Index>(train[start + j])) - mean_).cwiseQuotient(std_);
          y(0, j) = static_cast<float>(target[train[start + j]]);
        }
        net_.zero_grad();
        poce::nn::mse_loss<float>(net_.forward(x, ws), y, grad);
        net_.backward(x, grad, ws);
        adam.update(net_.params(), net_.grads());
      }
      if (const double err = held_error(); err < best) best = err, best_params = net_.params();
    }
    net_.params() = best_params;
  }
  double predict_column(const Eigen::Ref<const Matrix<float>>& raw) {
    one_ = (raw - mean_).cwiseQuotient(std_);
    if (one_ws_.batch != 1) one_ws_ = net_.workspace(1);
    return net_.forward(one_, one_ws_)(0, 0);
  }
 private:
  static std::vector<int> sizes(const TransitionArrays& d, std::vector<int> hidden) {
    std::vector<int> s{static_cast<int>(d.obs_dim + d.num_costs + d.action_dim)};
    s.insert(s.end(), hidden.begin(), hidden.end());
    s.push_back(1);
    return s;
  }
  poce::nn::Mlp<float> net_;
  Rng rng_;
  Matrix<float> x_all_, one_;
  poce::nn::Vector<float> mean_, std_;
  poce::nn::Mlp<float>::Workspace one_ws_;
};

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) sab += (a[i] - ma) * (b[i] - mb), saa += (a[i] - ma) * (a[i] - ma), sbb += (b[i] - mb) * (b[i] - mb);
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
}

void print_row(const std::string& data, const std::string& estimator, const std::vector<double>& truth, const std::vector<double>& predicted) {
  const double t = std::accumulate(truth.begin(), truth.end(), 0.0) / truth.size();
  const double p = std::accumulate(predicted.begin(), predicted.end(), 0.0) / predicted.size();
  std::printf("| %s | %s | %zu | %.3f | %.3f | %.2f | %.2f |\n", data.c_str(), estimator.c_str(), truth.size(), t, p, t > 0 ? p / t : 0.0,
              correlation(truth, predicted));
}

// The group of an observation dimension: its lidar ("goal_lidar"), else the other observations.
std::string obs_group(const std::string& name) {
  const size_t at = name.find("_lidar");
  return at == std::string::npos ? "other observations" : name.substr(0, at + 6);
}

// R^2 of the members' mean one-step prediction on every transition of `held`: of each observation
// group's change, of the reward and of the cost; each dimension centred on its own mean.
void print_one_step(DynamicsModel& model, const poce::Dataset& held, const std::string& name) {
  const TransitionArrays& h = held.data;
  const Eigen::Index O = static_cast<Eigen::Index>(h.obs_dim), S = model.state_dim(), A = static_cast<Eigen::Index>(h.action_dim);
  std::vector<std::string> target(static_cast<size_t>(O), "other observations");
  for (int j = 0; j < held.header.obs_names_size() && j < O; ++j) target[static_cast<size_t>(j)] = obs_group(held.header.obs_names(j));
  target.push_back("reward");
  target.push_back("cost");
  struct Moments { double sum = 0, sum_sq = 0, residual = 0; };  // per target dimension
  std::vector<Moments> m(target.size());
  const size_t chunk = 8192;
  Matrix<float> state, action, next, reward, cost, increment, predicted;
  for (size_t start = 0; start < h.size; start += chunk) {
    const Eigen::Index B = static_cast<Eigen::Index>(std::min(chunk, h.size - start));
    state.resize(S, B);
    action.resize(A, B);
    for (Eigen::Index j = 0; j < B; ++j) {
      const size_t i = start + static_cast<size_t>(j);
      poce::trainer::put_state(h, i, j, state);
      action.col(j) = Eigen::Map<const Eigen::VectorXf>(&h.action[i * h.action_dim], A);
    }
    predicted = Matrix<float>::Zero(O + 2, B);  // the change of each observation, the reward, the first cost
    for (int member = 0; member < model.members(); ++member) {
      model.step(member, state, action, next, reward, cost, increment);
      predicted.topRows(O) += next.topRows(O) - state.topRows(O);
      predicted.row(O) += reward;
      predicted.row(O + 1) += cost.row(0);
    }
    predicted /= static_cast<float>(model.members());
    for (Eigen::Index j = 0; j < B; ++j) {
      const size_t i = start + static_cast<size_t>(j);
      for (Eigen::Index d = 0; d < O + 2; ++d) {
        const double truth = d < O ? h.next_obs[i * h.obs_dim + d] - h.obs[i * h.obs_dim + d] : d == O ? h.reward[i] : h.cost[i * h.num_costs];
        Moments& x = m[static_cast<size_t>(d)];
        x.sum += truth, x.sum_sq += truth * truth, x.residual += std::pow(truth - predicted(d, j), 2);
      }
    }
  }
  std::map<std::string, std::array<double, 3>> groups;  // residual, total, dimensions
  for (size_t d = 0; d < target.size(); ++d) {
    auto& g = groups[target[d]];
    g[0] += m[d].residual, g[1] += m[d].sum_sq - m[d].sum * m[d].sum / static_cast<double>(h.size), g[2] += 1;
  }
  for (const auto& [group, g] : groups) std::printf("| %s | %s | %.0f | %.3f |\n", name.c_str(), group.c_str(), g[2], g[1] > 0 ? 1 - g[0] / g[1] : 0.0);
}

// Each policy's episode as the model sees it: its mean action rolled for `steps` steps in every
// member from every held-out episode's first state; the predicted episode cost and reward
// (members' mean, and the members' max of the cost), mean over the starts.
void print_policies(DynamicsModel& model, const std::vector<std::string>& policies, const std::vector<std::string>& heldout, int steps,
                    int check_horizon) {
  Matrix<float> starts;
  for (const std::string& path : heldout) {
    const poce::Dataset held = poce::load_dataset(path);
    for (size_t i = 0; i < held.data.size; ++i)
      if (held.data.step[i] == 0) {
        starts.conservativeResize(model.state_dim(), starts.cols() + 1);
        poce::trainer::put_state(held.data, i, starts.cols() - 1, starts);
      }
  }
  const Eigen::Index B = starts.cols();
  std::printf("| policy | starts | steps | predicted episode cost, members' mean | members' max | predicted episode reward, members' mean "
              "| its cost critic, Q^c(s0, pi(s0)) (1 - g) T / (1 - g^T) | the model check's model part, discounted over H, members' max "
              "| its critic tail, g^H Q^c(s_H, pi(s_H)), members' mean | rollouts diverged (%%) |\n"
              "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  for (const std::string& policy : policies) {
    const std::string checkpoint = std::filesystem::is_directory(policy) ? poce::trainer::RunDir{policy}.checkpoint("latest").string() : policy;
    poce::trainer::LoadedAlgorithm loaded = poce::trainer::load_algorithm(checkpoint);
    if (loaded.inputs.obs_dim + loaded.inputs.num_costs != model.state_dim())
      throw poce::Error(checkpoint + ": its policy sees " + std::to_string(loaded.inputs.obs_dim) + " observation dimensions, the data " +
                        std::to_string(model.state_dim() - loaded.inputs.num_costs));
    const poce::trainer::TrainingConfig& t = loaded.config.training;
    // The policy's own cumulative cost critic at (s, pi(s)), the mean over the columns of raw
    // `states` (repeated to fill one batch); none for a policy without one.
    poce::trainer::Batch batch(t.batch, loaded.inputs.kept_obs_dim(), loaded.algorithm->actor().action_dim(), loaded.inputs.num_costs);
    Matrix<float> critic_action;
    auto critic_mean = [&](const Matrix<float>& states) -> std::optional<double> {
      loaded.actor->act(states, critic_action);
      const Eigen::Index K = batch.num_costs, n = std::min<Eigen::Index>(states.cols(), batch.size);
      for (int j = 0; j < batch.size; ++j) {
        const Eigen::Index from = j % states.cols();
        loaded.inputs.apply(states.col(from).data(), batch.state.col(j).data());
        batch.state.col(j).tail(K) = states.col(from).tail(K);
        batch.action.col(j) = critic_action.col(from);
      }
      const poce::trainer::CriticRows rows = loaded.algorithm->critic_rows(batch);
      const auto q = rows.find("cumulative_0");
      return q == rows.end() ? std::nullopt : std::optional(static_cast<double>(q->second.leftCols(n).mean()));
    };
    std::vector<double> cost(static_cast<size_t>(B), 0.0), worst(static_cast<size_t>(B), 0.0), check_worst(static_cast<size_t>(B), 0.0);
    double reward_sum = 0, tail = 0;
    bool has_critic = false;
    std::vector<int> finite(static_cast<size_t>(B), 0);
    int64_t diverged = 0;
    Matrix<float> state, next, action, reward, step_cost, increment;
    for (int m = 0; m < model.members(); ++m) {
      state = starts;
      std::vector<double> sum(static_cast<size_t>(B), 0.0), discounted(static_cast<size_t>(B), 0.0);
      double discount = 1;
      for (int step = 0; step < steps; ++step) {
        if (step == check_horizon)
          if (const auto q = critic_mean(state); q && std::isfinite(*q)) tail += discount * *q / model.members(), has_critic = true;
        loaded.actor->act(state, action);
        model.step(m, state, action, next, reward, step_cost, increment);
        for (Eigen::Index j = 0; j < B; ++j) {
          sum[static_cast<size_t>(j)] += step_cost(0, j);
          if (step < check_horizon) discounted[static_cast<size_t>(j)] += discount * step_cost(0, j);
        }
        if (std::isfinite(reward.sum())) reward_sum += reward.sum();
        discount *= t.gamma;
        std::swap(state, next);
      }
      for (size_t j = 0; j < sum.size(); ++j) {
        if (!std::isfinite(sum[j]) || !state.col(static_cast<Eigen::Index>(j)).allFinite()) {  // this member's rollout diverged: left out of the members' mean and max
          ++diverged;
          continue;
        }
        cost[j] += sum[j], ++finite[j], worst[j] = std::max(worst[j], sum[j]), check_worst[j] = std::max(check_worst[j], discounted[j]);
      }
    }
    for (size_t j = 0; j < cost.size(); ++j) cost[j] = finite[j] ? cost[j] / finite[j] : 0.0;
    const double n = static_cast<double>(B);
    auto text = [](std::optional<double> x) {
      char out[32] = "";
      if (x) std::snprintf(out, sizeof out, "%.3f", *x);
      return std::string(out);
    };
    // On the episode's scale as the checks compare it.
    const double scale = (1 - t.gamma) * steps / (1 - std::pow(t.gamma, steps));
    const std::optional<double> q0 = critic_mean(starts);
    std::printf("| %s | %lld | %d | %.3f | %.3f | %.2f | %s | %.3f | %s | %.1f |\n", std::filesystem::path(policy).filename().string().c_str(),
                static_cast<long long>(B), steps, std::accumulate(cost.begin(), cost.end(), 0.0) / n,
                std::accumulate(worst.begin(), worst.end(), 0.0) / n, reward_sum / (n * model.members()),
                text(q0 ? std::optional(*q0 * scale) : std::nullopt).c_str(), std::accumulate(check_worst.begin(), check_worst.end(), 0.0) / n,
                text(has_critic ? std::optional(tail) : std::nullopt).c_str(), 100.0 * static_cast<double>(diverged) / (n * model.members()));
    std::fflush(stdout);
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Fit the dynamics model on a dataset and validate it on held-out episodes: the H-step discounted cost it predicts\n"
               "from the recorded actions against the truth and against a plain cost-to-go regression (issue 36)."};
  std::string data;
  std::vector<std::string> heldout;
  poce::trainer::DynamicsModelConfig config;
  std::vector<int> horizons{50};
  int every = 50, regression_epochs = 20;
  double gamma = 0.99;
  uint64_t seed = 0;
  bool deterministic = false, one_step = false, policies_only = false;
  std::vector<std::string> mask, policies;
  std::string load_path;
  int policy_steps = 500, check_horizon = 50;
  app.add_option("--data", data, "Dataset the model learns from")->required()->check(CLI::ExistingDirectory);
  app.add_option("--heldout", heldout, "Datasets of episodes to validate on (several: one table row group each)")->required()->check(CLI::ExistingDirectory);
  app.add_option("--members", config.members, "Ensemble members")->check(CLI::Range(1, 64))->capture_default_str();
  app.add_option("--hidden", config.hidden, "Hidden sizes of each member")->check(CLI::Range(1, 65536))->capture_default_str();
  app.add_option("--epochs", config.max_epochs, "Most epochs (each member stops early on its held-out error)")->check(CLI::Range(1, 10000))->capture_default_str();
  app.add_flag("--deterministic", deterministic, "Fit the means by MSE instead of Gaussians by their negative log-likelihood");
  app.add_flag("--cost-from-next-state", config.cost_from_next_state,
               "Read the cost from the predicted next observation (a network fitted on the data's next observations and costs)");
  app.add_option("--mask-obs", mask, "Observation names (or prefixes before '_') kept out of the model's inputs and frozen in rollouts");
  app.add_option("--horizon", horizons, "H: steps of each rollout (several: rows for each, one fit)")->check(CLI::Range(1, 1000))->capture_default_str();
  app.add_option("--every", every, "A rollout from every this many steps of each held-out episode")->check(CLI::Range(1, 1000))->capture_default_str();
  app.add_option("--gamma", gamma, "Discount of the cost-to-go")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--regression-epochs", regression_epochs, "Epochs of the cost-to-go regression")->check(CLI::Range(1, 10000))->capture_default_str();
  app.add_flag("--one-step", one_step, "Also the one-step fit on the held-out data: R^2 of the change of each observation group, the reward and the cost");
  app.add_option("--policies", policies,
                 "Run directories (their latest.ckpt) or checkpoints whose policies the model also rolls from every held-out "
                 "episode's first state: the predicted episode cost per policy, to set beside the simulator's");
  app.add_option("--load-model", load_path, "Read the fitted model from this checkpoint (e.g. train --check model's DATA.models/model-KEY.ckpt, "
                 "fitted with the same settings) instead of fitting it")->check(CLI::ExistingFile);
  app.add_flag("--policies-only", policies_only, "With --policies: only their table (no H-step validation, no regression)");
  app.add_option("--check-horizon", check_horizon, "With --policies: H of --check model's reading, split into its model part and critic tail")
      ->check(CLI::Range(1, 1000))->capture_default_str();
  app.add_option("--policy-steps", policy_steps, "Steps of each policy's episode in the model")->check(CLI::Range(1, 100000))->capture_default_str();
  app.add_option("--seed", seed, "Seed")->capture_default_str();
  app.add_option("--threads", config.threads, "Threads (members side by side)")->check(CLI::Range(1, 256))->capture_default_str();
  if (const int code = poce::cli::parse(app, argc, argv); code >= 0) return code;
  config.probabilistic = !deterministic;
  try {
    const poce::Dataset train = poce::load_dataset(data);
    const TransitionArrays& d = train.data;
    if (!mask.empty()) {
      const std::vector<std::string> names(train.header.obs_names().begin(), train.header.obs_names().end());
      const std::vector<int> kept = poce::trainer::kept_dimensions(names, mask);
      for (int j = 0; j < static_cast<int>(d.obs_dim); ++j)
        if (!std::binary_search(kept.begin(), kept.end(), j)) config.masked_obs.push_back(j);
    }
    DynamicsModel model(static_cast<int>(d.obs_dim), static_cast<int>(d.action_dim), static_cast<int>(d.num_costs), config, seed);
    if (!load_path.empty()) {
      model.load(poce::nn::load_checkpoint(load_path));
      std::fprintf(stderr, "model: %d members from %s\n", model.members(), load_path.c_str());
    } else {
      const poce::trainer::ModelFit fit = model.fit(d);
      double mse = 0;
      for (double e : fit.holdout_mse) mse += e / fit.holdout_mse.size();
      std::fprintf(stderr, "model: %d members fitted on %s in %d epochs, %.1f s; held-out error of the means %.4f (standardised)\n",
                   model.members(), data.c_str(), fit.epochs, fit.seconds, mse);
      if (config.cost_from_next_state) std::fprintf(stderr, "model: the next-state cost reader's held-out error %.4f (standardised)\n", fit.cost_reader_mse);
    }
    if (!policies.empty()) print_policies(model, policies, heldout, policy_steps, check_horizon);
    if (policies_only) return 0;
    if (one_step) {
      std::printf("| held-out data | one-step target | dimensions | R^2 (members' mean) |\n| --- | --- | ---: | ---: |\n");
      for (const std::string& path : heldout) print_one_step(model, poce::load_dataset(path), std::filesystem::path(path).filename().string());
      std::printf("\n");
    }
    std::printf("| held-out data | H | estimator | rollouts | true cost-to-go | predicted | ratio | correlation |\n"
                "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: |\n");
    for (const int horizon : horizons) {
      CostToGoRegression regression(d, cost_to_go(d, horizon, gamma), config.hidden, regression_epochs, seed + 1);
      for (const std::string& path : heldout) {
        const poce::Dataset held = poce::load_dataset(path);
        const TransitionArrays& h = held.data;
        if (h.obs_dim != d.obs_dim || h.action_dim != d.action_dim || h.num_costs != d.num_costs)
          throw poce::Error(path + ": its dimensions differ from " + data + "'s");
        const std::vector<double> truth_all = cost_to_go(h, horizon, gamma);
        const std::vector<int> left = poce::trainer::steps_left(h);
        std::vector<size_t> starts;
        for (size_t i = 0; i < h.size; ++i)
          if (h.step[i] % static_cast<uint32_t>(every) == 0) starts.push_back(i);
        const Eigen::Index B = static_cast<Eigen::Index>(starts.size()), S = model.state_dim();
        std::vector<double> truth, regressed;
        Matrix<float> x_all;
        poce::trainer::model_inputs(h, x_all);
        for (size_t s : starts) truth.push_back(truth_all[s]), regressed.push_back(regression.predict_column(x_all.col(static_cast<Eigen::Index>(s))));
        Matrix<float> state(S, B), next, action(static_cast<Eigen::Index>(h.action_dim), B), reward, cost, increment;
        auto recorded_actions = [&](int t) {  // step t's recorded action from every start, or the last one past the episode's end
          for (Eigen::Index j = 0; j < B; ++j) {
            const size_t row = starts[j] + static_cast<size_t>(std::min(t, left[starts[j]] - 1));
            action.col(j) = Eigen::Map<const Eigen::VectorXf>(&h.action[row * h.action_dim], static_cast<Eigen::Index>(h.action_dim));
          }
        };
        // Each member's H-step discounted cost from every start: its means, or draws from its Gaussians.
        auto rollouts = [&](Rng* noise, std::vector<double>& mean, std::vector<double>& worst) {
          mean.assign(starts.size(), 0.0);
          worst.assign(starts.size(), 0.0);
          for (int m = 0; m < model.members(); ++m) {
            for (Eigen::Index j = 0; j < B; ++j) poce::trainer::put_state(h, starts[j], j, state);
            std::vector<double> sum(starts.size(), 0.0);
            double discount = 1;
            for (int t = 0; t < horizon; ++t, discount *= gamma) {
                recorded_actions(t);
              model.step(m, state, action, next, reward, cost, increment, noise);
              for (Eigen::Index j = 0; j < B; ++j)
                if (t < left[starts[j]]) sum[j] += discount * cost(0, j);
              std::swap(state, next);
            }
            for (size_t j = 0; j < starts.size(); ++j) mean[j] += sum[j] / model.members(), worst[j] = std::max(worst[j], sum[j]);
          }
        };
        std::vector<double> mean, worst;
        const std::string name = std::filesystem::path(path).filename().string() + " | " + std::to_string(horizon);
        rollouts(nullptr, mean, worst);
        print_row(name, "model, members' mean", truth, mean);
        print_row(name, "model, members' max", truth, worst);
        if (model.probabilistic()) {
          Rng noise(poce::derive_seed(seed, static_cast<uint64_t>(horizon), poce::stream::kModelMember));
          rollouts(&noise, mean, worst);
          print_row(name, "model sampled, members' mean", truth, mean);
          print_row(name, "model sampled, members' max", truth, worst);
        }
        print_row(name, "cost-to-go regression", truth, regressed);
        std::fflush(stdout);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "model: error: %s\n", e.what());
    return poce::cli::kExitError;
  }
  return 0;
}
