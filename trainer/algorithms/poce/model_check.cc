#include "trainer/algorithms/poce/model_check.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "shared/error.h"
#include "trainer/algorithms/settings_flags.h"

namespace poce::trainer {
namespace {

constexpr uint64_t kModelSeed = 0;  // the model is a function of the data and its settings alone, so runs share it
const std::vector<int> kModelHidden{200, 200, 200};  // the validated size (experiments/model-validation)

DynamicsModelConfig model_config(const ModelCheckOptions& o, int threads) {
  DynamicsModelConfig c;
  c.members = o.members;
  c.hidden = kModelHidden;
  c.max_epochs = o.epochs;
  c.probabilistic = o.gaussian;
  c.cost_from_next_state = o.cost_from_next_state;
  c.threads = threads;
  return c;
}

uint64_t fnv1a(const std::string& text) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : text) h = (h ^ ch) * 1099511628211ull;
  return h;
}

}  // namespace

void add_model_check_flags(CLI::App& app, ModelCheckOptions& o) {
  const std::string group = "POCE's model check (--check model)";
  add_setting(app, "--model-check-every", o.every, "Updates between two model checks")->check(CLI::Range(1, 1000000))->group(group);
  add_setting(app, "--model-horizon", o.horizon, "H: steps of each rollout in the model, then the cost critic's value")
      ->check(CLI::Range(1, 1000))->group(group);
  add_setting(app, "--model-starts", o.starts, "Rollouts per check: half from the data's states, half from its episodes' first states")
      ->check(CLI::Range(2, 65536))->group(group);
  add_choice(app, "--model-pessimism", o.pessimism,
             {{"max", ModelPessimism::kMax}, {"mean", ModelPessimism::kMean}, {"mean-std", ModelPessimism::kMeanStd}},
             "How the members' estimates of a start combine: their max, mean, or mean + k std")->group(group);
  add_setting(app, "--model-pessimism-k", o.pessimism_k, "k of --model-pessimism mean-std")->check(CLI::NonNegativeNumber)->group(group);
  add_setting(app, "--model-max-disagreement", o.max_disagreement,
              "Above this (the members' mean std of the next observation, in the data's std units) a rollout has left the "
              "model's support and pays cost 1 per step from there; 0: never")
      ->check(CLI::NonNegativeNumber)->group(group);
  add_setting(app, "--model-members", o.members, "Ensemble members")->check(CLI::Range(1, 64))->group(group);
  add_setting(app, "--model-epochs", o.epochs, "Most epochs of the model's fit (each member stops early on held-out episodes)")
      ->check(CLI::Range(1, 10000))->group(group);
  add_switch(app, "--model-gaussian", o.gaussian, "Gaussian heads by their likelihood instead of means by MSE")->group(group);
  add_switch(app, "--model-cost-from-next-state", o.cost_from_next_state,
             "Read the cost from the predicted next observation instead of the members' cost heads")->group(group);
  add_setting(app, "--model-cache", o.cache, "Where fitted models are kept: auto (DATA.models beside the dataset), a directory, or none")
      ->group(group);
}

std::string model_cache_path(const ModelCheckOptions& o, const std::string& data_path, const TransitionArrays& raw) {
  if (o.cache == "none") return {};
  std::string key = "dynamics-model-v1";
  for (const auto& [column, crc] : column_digests(raw)) key += ";" + column + ":" + std::to_string(crc);
  key += ";members " + std::to_string(o.members) + ";epochs " + std::to_string(o.epochs) + ";gaussian " + std::to_string(o.gaussian) +
         ";cost-from-next-state " + std::to_string(o.cost_from_next_state);
  for (int h : kModelHidden) key += ";" + std::to_string(h);
  char name[40];
  std::snprintf(name, sizeof name, "model-%016llx.ckpt", static_cast<unsigned long long>(fnv1a(key)));
  std::filesystem::path dir = o.cache;
  if (o.cache == "auto") {
    std::filesystem::path data = std::filesystem::path(data_path).lexically_normal();
    if (data.filename().empty()) data = data.parent_path();  // a trailing separator
    dir = data.string() + ".models";
  }
  return (dir / name).string();
}

ModelCheck::ModelCheck(const ModelCheckOptions& options, double gamma) : options_(options), gamma_(gamma) {}

void ModelCheck::connect(const ModelAccess& access) {
  policy_ = &access.policy;
  raw_ = &access.raw;
  encode_ = access.encode;
  const TransitionArrays& d = access.raw;
  for (size_t i = 0; i < d.size; ++i)
    if (d.step[i] == 0) episode_starts_.push_back(i);
  if (episode_starts_.empty()) throw Error(access.data_path + ": --check model needs episodes that start in the data (step 0)");
  model_ = std::make_unique<DynamicsModel>(static_cast<int>(d.obs_dim), static_cast<int>(d.action_dim), static_cast<int>(d.num_costs),
                                           model_config(options_, access.threads), kModelSeed);
  const std::string cache = model_cache_path(options_, access.data_path, d);
  if (!cache.empty() && std::filesystem::exists(cache)) {
    try {
      model_->load(nn::load_checkpoint(cache));
      std::fprintf(stderr, "train: --check model: the dynamics model from %s\n", cache.c_str());
      return;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "train: --check model: %s is unreadable (%s): fitting again\n", cache.c_str(), e.what());
    }
  }
  std::fprintf(stderr, "train: --check model: fitting the dynamics model (%d members) on %zu transitions...\n", options_.members, d.size);
  const ModelFit fit = model_->fit(d);
  std::fprintf(stderr, "train: --check model: fitted in %.1f s (%d epochs)\n", fit.seconds, fit.epochs);
  if (cache.empty()) return;
  try {
    std::filesystem::create_directories(std::filesystem::path(cache).parent_path());
    nn::Checkpoint checkpoint;
    model_->save(checkpoint);
    nn::save_checkpoint(cache, checkpoint);  // through a temporary name: a run beside this one reads it whole or not at all
    std::fprintf(stderr, "train: --check model: kept in %s\n", cache.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "train: --check model: cannot keep the model in %s (%s): later runs fit it again\n", cache.c_str(), e.what());
  }
}

ModelEstimate ModelCheck::estimate(uint64_t seed, uint64_t index, const HorizonValues& values) {
  if (!model_) throw Error("POCE --check model: the run connected no data to the model check");
  const TransitionArrays& d = *raw_;
  const int members = model_->members(), S = options_.starts, K = static_cast<int>(d.num_costs);
  const Eigen::Index O = static_cast<Eigen::Index>(d.obs_dim);
  Rng rng(derive_seed(seed, index, stream::kModelCheckStarts));
  state_.resize(static_cast<size_t>(members));
  next_.resize(static_cast<size_t>(members));
  state_[0].resize(O + K, S);
  for (int j = 0; j < S; ++j) {
    put_state(d, j < S / 2 ? rng.below(d.size) : episode_starts_[rng.below(episode_starts_.size())], j, state_[0]);
  }
  for (int m = 1; m < members; ++m) state_[static_cast<size_t>(m)] = state_[0];
  start_max_cost_ = state_[0].bottomRows(K);
  // Per member, start and cost: the discounted cost and the increments' sum.
  std::vector<double> cumulative(static_cast<size_t>(members * S * K), 0.0), increment(cumulative.size(), 0.0);
  auto at = [&](int m, int j, int k) { return (static_cast<size_t>(m) * S + static_cast<size_t>(j)) * K + static_cast<size_t>(k); };
  std::vector<char> out(static_cast<size_t>(S), 0);  // left the model's support
  double discount = 1;
  for (int t = 0; t < options_.horizon; ++t, discount *= gamma_) {
    for (int m = 0; m < members; ++m) {
      Matrix<float>& state = state_[static_cast<size_t>(m)];
      Matrix<float>& next = next_[static_cast<size_t>(m)];
      policy_->act(state, action_);
      model_->step(m, state, action_, next, reward_, cost_, increment_);
      for (int j = 0; j < S; ++j)
        for (int k = 0; k < K; ++k) {
          if (out[static_cast<size_t>(j)]) {  // costly from here: cost 1, M at 1
            cost_(k, j) = 1.0f;
            increment_(k, j) = std::max(0.0f, 1.0f - state(O + k, j));
            next(O + k, j) = 1.0f;
          }
          cumulative[at(m, j, k)] += discount * cost_(k, j);
          increment[at(m, j, k)] += increment_(k, j);
        }
    }
    if (options_.max_disagreement > 0 && members > 1)
      for (int j = 0; j < S; ++j) {
        if (out[static_cast<size_t>(j)]) continue;
        double spread = 0;
        for (Eigen::Index o = 0; o < O; ++o) {
          double sum = 0, sum_sq = 0;
          for (int m = 0; m < members; ++m) sum += next_[static_cast<size_t>(m)](o, j), sum_sq += std::pow(next_[static_cast<size_t>(m)](o, j), 2);
          const double mean = sum / members;
          spread += std::sqrt(std::max(0.0, sum_sq / members - mean * mean)) / model_->obs_std(static_cast<int>(o));
        }
        if (spread / static_cast<double>(O) > options_.max_disagreement) out[static_cast<size_t>(j)] = 1;
      }
    std::swap(state_, next_);
  }
  for (int m = 0; m < members; ++m) {  // the cost critics beyond the horizon
    encode_(state_[static_cast<size_t>(m)], net_state_);
    values(net_state_, horizon_values_);
    for (int j = 0; j < S; ++j)
      for (int k = 0; k < K; ++k) {
        cumulative[at(m, j, k)] += discount * horizon_values_[static_cast<size_t>(k)](0, j);
        if (!state_[static_cast<size_t>(m)].col(j).allFinite()) cumulative[at(m, j, k)] = increment[at(m, j, k)] = NAN;  // diverged
      }
  }
  ModelEstimate e;
  e.cumulative.assign(static_cast<size_t>(K), 0.0);
  e.increment.assign(static_cast<size_t>(K), 0.0);
  // The members' estimates of start j by the pessimism rule, over the members whose rollout stayed
  // finite; none if none did.
  auto combine = [&](const std::vector<double>& v, int j, int k) -> std::optional<double> {
    double sum = 0, sum_sq = 0, worst = -INFINITY;
    int finite = 0;
    for (int m = 0; m < members; ++m) {
      const double x = v[at(m, j, k)];
      if (!std::isfinite(x)) continue;
      sum += x, sum_sq += x * x, worst = std::max(worst, x), ++finite;
    }
    if (finite == 0) return std::nullopt;
    const double mean = sum / finite;
    switch (options_.pessimism) {
      case ModelPessimism::kMax: return worst;
      case ModelPessimism::kMean: return mean;
      case ModelPessimism::kMeanStd: break;
    }
    return mean + options_.pessimism_k * std::sqrt(std::max(0.0, sum_sq / finite - mean * mean));
  };
  const double costly = (1 - std::pow(gamma_, options_.horizon)) / (1 - gamma_);  // cost 1 at every step of the horizon
  for (int j = 0; j < S; ++j)
    for (int k = 0; k < K; ++k) {
      const std::optional<double> c = combine(cumulative, j, k), d = combine(increment, j, k);
      if (!c || !d) out[static_cast<size_t>(j)] = 1;  // every member's rollout diverged: it left the model's support
      e.cumulative[static_cast<size_t>(k)] += c.value_or(costly) / S;
      e.increment[static_cast<size_t>(k)] += d.value_or(std::max(0.0f, 1.0f - start_max_cost_(k, j))) / S;
    }
  e.out_of_support = static_cast<double>(std::count(out.begin(), out.end(), 1)) / S;
  return e;
}

}  // namespace poce::trainer
