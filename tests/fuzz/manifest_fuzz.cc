// Fuzz target for a dataset's manifest (protobuf text format): beside a fixed valid two-shard
// dataset, any manifest must be verified or rejected with a poce::Error. Mutated as a
// DatasetManifest message (tests/fuzz/proto_mutator.h), when built with POCE_STRUCTURED_MUTATOR, else as text.
#include <cstdint>
#include <string>

#include "poce/shard.pb.h"
#include "shared/dataset.h"
#include "shared/error.h"
#include "tests/fuzz/fuzz_input.h"
#include "tests/fuzz/proto_mutator.h"

#ifdef POCE_STRUCTURED_MUTATOR
extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);
extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  return poce::fuzz::mutate_text_message<poce::shard::DatasetManifest>(data, size, max_size, seed, LLVMFuzzerMutate);
}
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string dir = [] {
    const std::string d = poce::fuzz::scratch_dir() + "/dataset";
    poce::write_synthetic_dataset(poce::fuzz::seed_dataset_spec(), d);
    return d;
  }();
  poce::fuzz::write_input(data, size, std::string("dataset/") + poce::kManifestName);
  try {
    poce::verify_path(dir);
  } catch (const poce::Error&) {
  }
  return 0;
}
