// Fuzz target for the shard reader: any input must be read or rejected with a poce::Error,
// never crash, hang or throw anything else. Built for libFuzzer by scripts/fuzz.sh
// and driven by tests/fuzz_test.cc with deterministic mutations in the normal build. With
// POCE_STRUCTURED_MUTATOR (the shard_reader_structured_fuzzer target) libFuzzer mutates through
// tests/fuzz/shard_mutator.h, which keeps lengths and CRCs valid.
#include <cstdint>

#include "shared/shard.h"
#include "tests/fuzz/fuzz_input.h"
#ifdef POCE_STRUCTURED_MUTATOR
#include "tests/fuzz/shard_mutator.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);
extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  return poce::fuzz::mutate_shard(data, size, max_size, seed, LLVMFuzzerMutate);
}
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    poce::load_shard(poce::fuzz::write_input(data, size, "input.shard"));
  } catch (const poce::Error&) {
  }
  return 0;
}
