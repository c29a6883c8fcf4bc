// Fuzz target for the policy file loader: any file given to collect --behaviour-safe (or found
// by --behaviour-checkpoints) must load and act, or be rejected with a poce::Error. With
// POCE_STRUCTURED_MUTATOR the input is mutated as a PolicyFile message (tests/fuzz/
// proto_mutator.h) and its CRC made valid again.
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "nn/policy_file.h"
#include "shared/crc32c.h"
#include "shared/error.h"
#include "tests/fuzz/fuzz_input.h"

#ifdef POCE_STRUCTURED_MUTATOR
#include "tests/fuzz/proto_mutator.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);
extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  constexpr size_t kCrcBytes = 4;  // the file: the message, then its masked CRC32C
  std::mt19937 rng(seed);
  poce::nn::PolicyFile policy;
  if (size < kCrcBytes || rng() % 8 == 0 || !policy.ParseFromArray(data, static_cast<int>(size - kCrcBytes)))
    return LLVMFuzzerMutate(data, size, max_size);
  poce::fuzz::mutate_message(policy, rng, LLVMFuzzerMutate);
  std::string bytes = policy.SerializeAsString();
  const uint32_t crc = poce::mask_crc(poce::crc32c(bytes.data(), bytes.size()));
  for (size_t i = 0; i < kCrcBytes; ++i) bytes.push_back(static_cast<char>(crc >> (8 * i)));
  if (bytes.size() > max_size) return LLVMFuzzerMutate(data, size, max_size);
  std::memcpy(data, bytes.data(), bytes.size());
  return bytes.size();
}
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const poce::nn::PolicyFile file = poce::nn::load_policy_file(poce::fuzz::write_input(data, size, "input.policy"));
    if (file.obs_dim() > 4096 || file.mean_params_size() > (1 << 22)) return 0;  // loads, but too large to play here
    poce::nn::PolicyPlayer player(file);
    std::vector<float> obs(player.obs_dim(), 0.5f), action(player.action_dim());
    poce::Rng rng(1);
    player.act(obs, {}, rng, action);
  } catch (const poce::Error&) {
  }
  return 0;
}
