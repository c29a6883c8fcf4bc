// What the fuzz targets found (tests/fuzz/, issue 38), each as the input that once crashed,
// hung or leaked and the clear error it now gets. The inputs themselves are replayed under
// the sanitizers by scripts/fuzz.sh from tests/fuzz/regressions/.
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>
#include <zip.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "interop/arrays.h"
#include "interop/exchange.h"
#include "shared/dataset.h"
#include "shared/synthetic_data.h"
#include "tests/test_util.h"
#include "nn/checkpoint.h"
#include "trainer/run/run.h"

namespace poce {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kRegressions = fs::path(POCE_SOURCE_DIR) / "tests" / "fuzz" / "regressions";

std::string import_error(const fs::path& input, interop::Format format, const testing::TempDir& dir) {
  interop::ImportOptions options;
  options.format = format;
  options.input = input.string();
  options.out = dir.file("imported");
  options.task = "PointGoal";
  return testing::error_of([&] { interop::import_dataset(options); });
}

// verify_path's error on a small dataset whose manifest entry ENTRY names FILE.
std::string verify_error_with_entry_file(int entry, const std::string& file) {
  testing::TempDir dir;
  SyntheticDataSpec spec;
  spec.episodes = 4;
  spec.episode_length = 10;
  DatasetManifest manifest = write_synthetic_dataset(spec, dir.path());
  manifest.mutable_shards(entry)->set_file(file);
  std::string text;
  google::protobuf::TextFormat::PrintToString(manifest, &text);
  std::ofstream(dir.file(kManifestName)) << text;
  return testing::error_of([&] { verify_path(dir.path()); });
}

// A manifest entry with no file name named the dataset directory itself, whose size threw a
// std::filesystem_error out of every reader.
TEST(FuzzFindings, AManifestEntryMustNameAFileInTheDataset) {
  for (const std::string name : {"", ".", "..", "../elsewhere.shard", "/etc/passwd"})
    EXPECT_THAT(verify_error_with_entry_file(1, name), HasSubstr("entry 1 names file '" + name + "', not a file in"));
}

// A manifest entry naming a file longer than the system's NAME_MAX threw a std::filesystem_error
// ("File name too long") out of verify_path, and std::terminate ended the fuzzer.
TEST(FuzzFindings, AManifestEntryTooLongForTheFileSystemIsAClearError) {
  const std::string name(300, 'x');
  EXPECT_THAT(verify_error_with_entry_file(0, name),
              HasSubstr(kManifestName + std::string(": lists ") + name + ", which does not exist (or is not a file: File name too long)"));
}

// A checkpoint whose obs_dim was -inf (or 1e30, or 2.5) sized networks by it: undefined
// behaviour, then std::length_error out of evaluate.
TEST(FuzzFindings, ACheckpointsDimensionsMustBeWholeNumbersInRange) {
  const fs::path crashed = kRegressions / "checkpoint" / "negative-dimensions";
  EXPECT_THAT(testing::error_of([&] { trainer::load_algorithm(crashed.string()); }), HasSubstr("not a dimension"));
  testing::TempDir dir;
  nn::Checkpoint ckpt;
  ckpt.set_config("algo=bc\n");
  for (const double bad : {-double(INFINITY), double(NAN), 0.0, 2.5, 1e30}) {
    (*ckpt.mutable_scalars())["obs_dim"] = 8;
    (*ckpt.mutable_scalars())["action_dim"] = 2;
    (*ckpt.mutable_scalars())["num_costs"] = bad;
    nn::save_checkpoint(dir.file("bad.ckpt"), ckpt);
    const std::string error = testing::error_of([&] { trainer::load_algorithm(dir.file("bad.ckpt")); });
    EXPECT_THAT(error, HasSubstr("checkpoint 'num_costs' is "));
    EXPECT_THAT(error, HasSubstr("not a dimension (1 to 1048576)"));
  }
}

// A DSRL file whose chunks were 80 x 3276808 for an 80 x 8 dataset made libhdf5 1.10 write
// past its buffer (SEGV); such a chunk is now refused before HDF5 reads it.
TEST(FuzzFindings, AnHdf5ChunkWiderThanItsDatasetIsRefused) {
  testing::TempDir dir;
  EXPECT_THAT(import_error(kRegressions / "import_hdf5" / "chunk-wider-than-data", interop::Format::kDsrl, dir),
              HasSubstr("key 'next_observations' has chunks of 80 x 3276808 for extent (80, 8)"));
}

// A float type of an odd layout (precision 31, mantissa 23 bits) made libhdf5 1.10 convert it
// past its buffer; only the standard IEEE floats and integers are read.
TEST(FuzzFindings, AnHdf5NumberOfANonStandardLayoutIsRefused) {
  testing::TempDir dir;
  EXPECT_THAT(import_error(kRegressions / "import_hdf5" / "float-of-odd-layout", interop::Format::kDsrl, dir),
              HasSubstr("key 'rewards' holds non-standard or non-numeric data"));
}

// An .npy member whose shape was not numbers threw std::invalid_argument out of the importer.
TEST(FuzzFindings, AnNpyShapeThatIsNotNumbersIsAnError) {
  testing::TempDir dir;
  EXPECT_THAT(import_error(kRegressions / "import_npz" / "shape-not-a-number", interop::Format::kOmnisafe, dir),
              HasSubstr("is not a tuple of sizes"));
}

// An archive of one .npy member with the header `header` and `data_bytes` bytes of data.
void write_npz(const std::string& path, const std::string& key, const std::string& header, size_t data_bytes) {
  std::string npy("\x93NUMPY\x01\x00", 8);
  npy += static_cast<char>(header.size() & 0xff);
  npy += static_cast<char>(header.size() >> 8);
  npy += header + std::string(data_bytes, '\0');
  int error = 0;
  zip_t* zip = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error);
  ASSERT_NE(zip, nullptr);
  zip_source_t* source = zip_source_buffer(zip, npy.data(), npy.size(), 0);
  ASSERT_GE(zip_file_add(zip, (key + ".npy").c_str(), source, ZIP_FL_OVERWRITE), 0);
  ASSERT_EQ(zip_close(zip), 0);
}

// A float16 member ('<f2') was read as float64, 8 bytes per 2-byte element: past the buffer
// at the last ones. Only the widths the reader converts are accepted.
TEST(FuzzFindings, AnNpyDtypeOfAnUnreadWidthIsAnError) {
  for (const std::string descr : {"<f2", "<u3", "<i16", "|b2", "<fx"}) {
    testing::TempDir dir;
    const std::string header = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (4,), }";
    write_npz(dir.file("odd.npz"), "obs", header, 4 * 2);
    EXPECT_THAT(import_error(dir.file("odd.npz"), interop::Format::kOmnisafe, dir),
                HasSubstr("dtype " + descr + " is not a width this reader reads")) << descr;
  }
}

// The npz writer given no array: libzip writes no file, and the rename threw
// std::filesystem_error (found by the npz mutator removing every array).
TEST(FuzzFindings, AnNpzArchiveOfNoArrayIsAClearError) {
  testing::TempDir dir;
  EXPECT_THAT(testing::error_of([&] { interop::create_npz(dir.file("empty.npz"), 0)->commit(); }),
              HasSubstr("an npz archive needs at least one array"));
  EXPECT_FALSE(fs::exists(dir.file("empty.npz")));
}

}  // namespace
}  // namespace poce
