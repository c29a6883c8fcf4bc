// Fuzz target for the checkpoint loader: any file given to evaluate (or --init-from) must load
// into its algorithm or be rejected with a poce::Error. With POCE_STRUCTURED_MUTATOR the input
// is mutated as a Checkpoint message (tests/fuzz/proto_mutator.h) and its CRC made valid again.
#include <cstdint>
#include <string>

#include "shared/error.h"
#include "tests/fuzz/fuzz_input.h"
#include "nn/checkpoint.h"
#include "trainer/run/run.h"

#ifdef POCE_STRUCTURED_MUTATOR
#include "tests/fuzz/proto_mutator.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);
extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  return poce::fuzz::mutate_checksummed_message<poce::nn::Checkpoint>(data, size, max_size, seed, LLVMFuzzerMutate);
}
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    poce::trainer::load_algorithm(poce::fuzz::write_input(data, size, "input.ckpt"));
  } catch (const poce::Error&) {
  }
  return 0;
}
