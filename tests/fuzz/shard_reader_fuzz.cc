// Fuzz target for the shard reader: any input must be read or rejected with a poce::Error,
// never crash, hang or throw anything else. Built for libFuzzer by scripts/fuzz-reader.sh
// and driven by tests/fuzz_test.cc with deterministic mutations in the normal build. With
// POCE_STRUCTURED_MUTATOR (the shard_reader_structured_fuzzer target) libFuzzer mutates through
// tests/fuzz/shard_mutator.h, which keeps lengths and CRCs valid.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>

#include "shared/shard.h"
#ifdef POCE_STRUCTURED_MUTATOR
#include "tests/fuzz/shard_mutator.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);
extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  return poce::fuzz::mutate_shard(data, size, max_size, seed, LLVMFuzzerMutate);
}
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The reader works on files; the input goes through one per process.
  static const std::string path = "/tmp/poce_fuzz_input_" + std::to_string(::getpid()) + ".shard";
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (!file) std::abort();
  std::fwrite(data, 1, size, file);
  std::fclose(file);
  try {
    poce::load_shard(path);
  } catch (const poce::Error&) {
  }
  return 0;
}
