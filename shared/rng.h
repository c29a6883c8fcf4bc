#pragma once
// The project's one random generator: xoshiro256**, seeded by SplitMix64, with
// platform-independent conversions (std:: distributions differ between libraries).
#include <array>
#include <cmath>
#include <cstdint>

namespace poce {

inline uint64_t splitmix64(uint64_t& x) {
  uint64_t z = (x += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// A seed for a sub-stream (a shard, an episode) derived from a parent seed and indices.
inline uint64_t derive_seed(uint64_t seed, uint64_t a, uint64_t b = 0) {
  uint64_t x = seed;
  uint64_t h = splitmix64(x);
  x = h ^ (a * 0xd1b54a32d192ed03ull);
  h = splitmix64(x);
  x = h ^ (b * 0x8cb92ba72f3d8dd7ull);
  return splitmix64(x);
}

// The named random streams: derive_seed(seed, index, stream). Distinct streams never share a
// seed, so no evaluation layout is ever a collected one.
namespace stream {
inline constexpr uint64_t kLayout = 0;            // collect: episode e's layout (index e)
inline constexpr uint64_t kBehaviour = 1;         // collect: episode e's behaviour draws
inline constexpr uint64_t kEvaluationLayout = 2;  // train, evaluate: evaluation episode e's layout
inline constexpr uint64_t kBatch = 7;             // train: the batch of update step t (index t)
inline constexpr uint64_t kDiagnosticBatch = 9;   // train: the fixed batch of the critic diagnostics
inline constexpr uint64_t kEvaluationActions = 10;  // evaluate --sample-actions: the policy's noise
inline constexpr uint64_t kOnlineCheckLayout = 11;  // train --check online: check episode e's layout
inline constexpr uint64_t kModelMember = 12;        // the dynamics model: member m's initialisation and shuffles
inline constexpr uint64_t kModelCheckStarts = 13;   // train --check model: check c's start states
// 14: the latent model's streams, removed with it; not reused, so that no other stream takes its seeds
inline constexpr uint64_t kBehaviourEnvs = 15;      // train-behaviour: sub-environment i's seed in epoch e (index e * N + i)
inline constexpr uint64_t kBehaviourNoise = 16;     // train-behaviour: epoch e's action noise
inline constexpr uint64_t kBehaviourMinibatches = 17;  // train-behaviour: epoch e's minibatch order
inline constexpr uint64_t kBehaviourInit = 18;      // train-behaviour: the networks' initialisation (index 0)
}  // namespace stream

class Rng {
 public:
  using State = std::array<uint64_t, 4>;

  explicit Rng(uint64_t seed = 0) { reseed(seed); }

  void reseed(uint64_t seed) {
    for (auto& word : state_) word = splitmix64(seed);
  }

  uint64_t next_u64() {
    const uint64_t result = rotl(state_[1] * 5, 7) * 9;
    const uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }

  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n).
  uint64_t below(uint64_t n) { return static_cast<uint64_t>(uniform() * static_cast<double>(n)); }
  bool bernoulli(double p) { return uniform() < p; }

  // Standard normal by Box-Muller (one value per call; the pair's second is discarded
  // so that the state alone determines the stream).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

  const State& state() const { return state_; }
  void set_state(const State& s) { state_ = s; }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  State state_{};
};

}  // namespace poce
