// Fuzz target for the importers: any DSRL HDF5 file (POCE_FUZZ_HDF5) or OmniSafe npz archive
// must import or be rejected with a poce::Error, never crash, hang or throw anything else. With
// POCE_STRUCTURED_MUTATOR the file is mutated as its named arrays (tests/fuzz/array_mutator.h).
#include <cstdint>
#include <string>

#include "interop/arrays.h"
#include "interop/exchange.h"
#include "shared/error.h"
#include "tests/fuzz/fuzz_input.h"

namespace {
#ifdef POCE_FUZZ_HDF5
constexpr poce::interop::Format kFormat = poce::interop::Format::kDsrl;
const std::string kExtension = ".hdf5";
#else
constexpr poce::interop::Format kFormat = poce::interop::Format::kOmnisafe;
const std::string kExtension = ".npz";
#endif
}  // namespace

#ifdef POCE_STRUCTURED_MUTATOR
#include "tests/fuzz/array_mutator.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);
extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
#ifdef POCE_FUZZ_HDF5
  // HDF5's own parser is libhdf5's, not ours: its files are mutated only through the library.
  return poce::fuzz::mutate_container(data, size, max_size, seed, LLVMFuzzerMutate, poce::interop::open_hdf5,
                                      poce::interop::create_hdf5, kExtension, false);
#else
  return poce::fuzz::mutate_container(
      data, size, max_size, seed, LLVMFuzzerMutate, poce::interop::open_npz,
      [](const std::string& path) { return poce::interop::create_npz(path, 0); }, kExtension, true);
#endif
}
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  poce::interop::ImportOptions options;
  options.format = kFormat;
  options.input = poce::fuzz::write_input(data, size, "input" + kExtension);
  options.out = poce::fuzz::scratch_dir() + "/imported";
  options.task = "PointGoal";  // used where the file has no poce_header
  options.force = true;
  try {
    poce::interop::import_dataset(options);
  } catch (const poce::Error&) {
  }
  return 0;
}
