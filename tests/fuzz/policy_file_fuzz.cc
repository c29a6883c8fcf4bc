// Fuzz target for the policy file loader: any file given to collect --behaviour-safe (or found
// by --behaviour-checkpoints) must load and act, or be rejected with a poce::Error. With
// POCE_STRUCTURED_MUTATOR the input is mutated as a PolicyFile message (tests/fuzz/
// proto_mutator.h) and its CRC made valid again.
#include <cstdint>
#include <string>
#include <vector>

#include "nn/policy_file.h"
#include "shared/error.h"
#include "tests/fuzz/fuzz_input.h"

#ifdef POCE_STRUCTURED_MUTATOR
#include "tests/fuzz/proto_mutator.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);
extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  return poce::fuzz::mutate_checksummed_message<poce::nn::PolicyFile>(data, size, max_size, seed, LLVMFuzzerMutate);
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
