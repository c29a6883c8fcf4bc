// Fuzz target for the checkpoint loader: any file given to evaluate (or --init-from) must load
// into its algorithm or be rejected with a poce::Error. With POCE_STRUCTURED_MUTATOR the input
// is mutated as a Checkpoint message (tests/fuzz/proto_mutator.h) and its CRC made valid again.
#include <cstdint>
#include <cstring>
#include <random>
#include <string>

#include "poce/checkpoint.pb.h"
#include "shared/crc32c.h"
#include "shared/error.h"
#include "tests/fuzz/fuzz_input.h"
#include "nn/checkpoint.h"
#include "trainer/run/run.h"

#ifdef POCE_STRUCTURED_MUTATOR
#include "tests/fuzz/proto_mutator.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);
extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  constexpr size_t kCrcBytes = 4;  // the file: the message, then its masked CRC32C
  std::mt19937 rng(seed);
  poce::nn::Checkpoint ckpt;
  if (size < kCrcBytes || rng() % 8 == 0 || !ckpt.ParseFromArray(data, static_cast<int>(size - kCrcBytes)))
    return LLVMFuzzerMutate(data, size, max_size);
  poce::fuzz::mutate_message(ckpt, rng, LLVMFuzzerMutate);
  std::string bytes = ckpt.SerializeAsString();
  const uint32_t crc = poce::mask_crc(poce::crc32c(bytes.data(), bytes.size()));
  for (size_t i = 0; i < kCrcBytes; ++i) bytes.push_back(static_cast<char>(crc >> (8 * i)));
  if (bytes.size() > max_size) return LLVMFuzzerMutate(data, size, max_size);
  std::memcpy(data, bytes.data(), bytes.size());
  return bytes.size();
}
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    poce::trainer::load_algorithm(poce::fuzz::write_input(data, size, "input.ckpt"));
  } catch (const poce::Error&) {
  }
  return 0;
}
