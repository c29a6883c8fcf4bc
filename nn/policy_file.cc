#include "nn/policy_file.h"

#include <fstream>
#include <sstream>

#include "nn/checkpoint.h"
#include "shared/crc32c.h"
#include "shared/error.h"

namespace poce::nn {
namespace {

Activation activation_named(const std::string& name, const std::string& path) {
  if (name == "tanh") return Activation::kTanh;
  if (name == "relu") return Activation::kRelu;
  throw Error(path + ": hidden_activation '" + name + "' is neither tanh nor relu");
}

std::vector<int> hidden_of(const PolicyFile& f) { return {f.hidden().begin(), f.hidden().end()}; }

}  // namespace

void save_policy_file(const std::string& path, const PolicyFile& file) {
  PolicyFile f = file;
  f.set_format_version(kPolicyFileVersion);
  save_checksummed(path, f, "policy file");
}

PolicyFile load_policy_file(const std::string& path) {
  PolicyFile f;
  load_checksummed(path, f, "policy file");
  if (f.format_version() != kPolicyFileVersion)
    throw Error(path + ": policy file format version " + std::to_string(f.format_version()) + ", this build reads " +
                std::to_string(kPolicyFileVersion));
  auto bad = [&](const std::string& field, size_t got, size_t want) {
    if (got != want)
      throw Error(path + ": policy file field " + field + " has " + std::to_string(got) + " values, expected " + std::to_string(want));
  };
  if (f.obs_dim() < 1 || f.obs_dim() > (1u << 20) || f.action_dim() < 1 || f.action_dim() > 1024)
    throw Error(path + ": policy file obs_dim " + std::to_string(f.obs_dim()) + " or action_dim " + std::to_string(f.action_dim()) + " out of range");
  for (uint32_t h : f.hidden())
    if (h < 1 || h > 65536) throw Error(path + ": policy file hidden width " + std::to_string(h) + " out of range");
  activation_named(f.hidden_activation(), path);
  std::vector<int> sizes = hidden_of(f);
  sizes.insert(sizes.begin(), static_cast<int>(f.obs_dim()));
  sizes.push_back(static_cast<int>(f.action_dim()));
  size_t params = 0;
  for (size_t l = 0; l + 1 < sizes.size(); ++l) params += static_cast<size_t>(sizes[l]) * sizes[l + 1] + sizes[l + 1];
  bad("mean_params", f.mean_params_size(), params);
  bad("log_std", f.log_std_size(), f.action_dim());
  bad("obs_mean", f.obs_mean_size(), f.obs_dim());
  bad("obs_std", f.obs_std_size(), f.obs_dim());
  auto finite = [&](const std::string& field, const auto& values, bool positive) {
    for (int i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i]) || (positive && !(values[i] > 0)))
        throw Error(path + ": policy file field " + field + "[" + std::to_string(i) + "] is " + std::to_string(values[i]));
  };
  finite("mean_params", f.mean_params(), false);
  finite("log_std", f.log_std(), false);
  finite("obs_mean", f.obs_mean(), false);
  finite("obs_std", f.obs_std(), true);
  if (!(f.obs_clip() > 0)) throw Error(path + ": policy file obs_clip must be positive");
  return f;
}

std::string policy_digest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open policy file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string bytes = buffer.str();
  char hex[9];
  std::snprintf(hex, sizeof hex, "%08x", crc32c(bytes.data(), bytes.size()));
  return hex;
}

PolicyPlayer::PolicyPlayer(const PolicyFile& f)
    : task_(f.task()),
      policy_(static_cast<int>(f.obs_dim()), static_cast<int>(f.action_dim()), hidden_of(f), activation_named(f.hidden_activation(), f.task()), 0.0),
      obs_mean_(f.obs_mean().begin(), f.obs_mean().end()),
      obs_std_(f.obs_std().begin(), f.obs_std().end()),
      obs_clip_(f.obs_clip()),
      ws_(policy_.workspace(1)),
      input_(f.obs_dim(), 1),
      raw_(f.obs_dim()) {
  std::copy(f.mean_params().begin(), f.mean_params().end(), policy_.mean_net().params().data());
  std::copy(f.log_std().begin(), f.log_std().end(), policy_.log_std().data());
}

void PolicyPlayer::act(std::span<const float> obs, std::span<const float> max_cost, Rng& rng, std::span<float> action, bool sample) {
  if (obs.size() + max_cost.size() != raw_.size() || action.size() != static_cast<size_t>(action_dim()))
    throw Error("the " + task_ + " policy reads " + std::to_string(raw_.size()) + " values and writes " + std::to_string(action_dim()) +
                ", given " + std::to_string(obs.size() + max_cost.size()) + " and " + std::to_string(action.size()));
  std::copy(obs.begin(), obs.end(), raw_.begin());
  std::copy(max_cost.begin(), max_cost.end(), raw_.begin() + obs.size());
  for (size_t j = 0; j < raw_.size(); ++j) input_(j, 0) = std::clamp((raw_[j] - obs_mean_[j]) / obs_std_[j], -obs_clip_, obs_clip_);
  const Matrix<float>& mean = policy_.mean(input_, ws_);
  for (int i = 0; i < action_dim(); ++i) {
    const double a = mean(i, 0) + (sample ? std::exp(policy_.log_std()[i]) * rng.normal() : 0.0);
    action[i] = static_cast<float>(std::clamp(a, -1.0, 1.0));
  }
}

}  // namespace poce::nn
