#pragma once
// Policy files (proto/poce/policy.proto): a trained Gaussian policy with its observation
// normaliser, versioned and checksummed like a checkpoint, and the player that acts with one
// (what collect drives episodes by).
#include <span>
#include <string>

#include "nn/gaussian_policy.h"
#include "poce/policy.pb.h"
#include "shared/rng.h"

namespace poce::nn {

using policy::PolicyFile;
inline constexpr uint32_t kPolicyFileVersion = 1;

void save_policy_file(const std::string& path, const PolicyFile& file);
// Throws naming the path and the field when the file is damaged, of another version, or its
// sizes disagree with each other.
PolicyFile load_policy_file(const std::string& path);
// The file's CRC32C as 8 hex digits: how dataset provenance names the policy it played.
std::string policy_digest(const std::string& path);

// The file's policy as an actor: one state (the task's observation, then M) at a time.
class PolicyPlayer {
 public:
  explicit PolicyPlayer(const PolicyFile& file);
  const std::string& task() const { return task_; }
  int obs_dim() const { return static_cast<int>(raw_.size()); }
  int action_dim() const { return policy_.action_dim(); }
  // Samples a ~ N(mean(s), std) with `rng` (or takes the mean when !sample), clipped to [-1, 1].
  void act(std::span<const float> obs, std::span<const float> max_cost, Rng& rng, std::span<float> action, bool sample = true);

 private:
  std::string task_;
  GaussianPolicy<float> policy_;
  std::vector<float> obs_mean_, obs_std_;
  float obs_clip_;
  GaussianPolicy<float>::Workspace ws_;
  Matrix<float> input_;
  std::vector<float> raw_;
};

}  // namespace poce::nn
