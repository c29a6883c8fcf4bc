// Exchange with DSRL HDF5 and OmniSafe npz: bit-exact round trips, imports of foreign files,
// and a clear error without any output for each kind of bad input (built with the same
// container writers the exporter uses).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "interop/arrays.h"
#include "interop/exchange.h"
#include "shared/dataset.h"
#include "shared/synthetic_data.h"
#include "tests/test_util.h"

namespace poce::interop {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

const Format kFormats[] = {Format::kDsrl, Format::kOmnisafe};
std::string extension(Format f) { return f == Format::kDsrl ? ".hdf5" : ".npz"; }

std::unique_ptr<ArraySink> create(Format f, const std::string& path) { return f == Format::kDsrl ? create_hdf5(path) : create_npz(path, 0); }

// A foreign file of `episodes` episodes of `length` steps (obs 3, action 2, one cost), as
// another toolkit would write it; `spoil` changes it before it is written.
struct ForeignFile {
  size_t episodes = 3, length = 4;
  std::vector<float> obs, next_obs, action, reward, cost;
  std::vector<uint8_t> terminal, timeout;
  explicit ForeignFile(bool binary_costs = false) {
    const size_t n = episodes * length;
    for (size_t i = 0; i < n; ++i) {
      for (int j = 0; j < 3; ++j) {
        obs.push_back(0.1f * i + j);
        next_obs.push_back(0.1f * (i + 1) + j);
      }
      action.insert(action.end(), {0.5f, -0.5f});
      reward.push_back(1.0f);
      cost.push_back(binary_costs ? float(i % 3 == 1) : 0.25f * float(i % 5));
      terminal.push_back(i == length - 1);                      // the first episode terminates
      timeout.push_back(i % length == length - 1 && i != length - 1);  // the others time out
    }
  }
  void write(Format f, const std::string& path) const {
    const size_t n = reward.size();
    std::vector<float> done(n);  // alive until commit(), as the sinks require
    for (size_t i = 0; i < n; ++i) done[i] = terminal[i] || timeout[i];
    auto sink = create(f, path);
    const bool dsrl = f == Format::kDsrl;
    const Shape scalar{n, dsrl ? size_t{0} : size_t{1}};
    sink->add_floats(dsrl ? "observations" : "obs", obs.data(), {n, 3});
    sink->add_floats(dsrl ? "next_observations" : "next_obs", next_obs.data(), {n, 3});
    sink->add_floats(dsrl ? "actions" : "action", action.data(), {n, 2});
    sink->add_floats(dsrl ? "rewards" : "reward", reward.data(), scalar);
    sink->add_floats(dsrl ? "costs" : "cost", cost.data(), scalar);
    if (dsrl) {
      sink->add_flags("terminals", terminal.data(), scalar);
      sink->add_flags("timeouts", timeout.data(), scalar);
    } else {
      sink->add_floats("done", done.data(), scalar);
    }
    sink->commit();
  }
};

TEST(Exchange, RoundTripsEveryColumnBitExactlyInBothFormats) {
  testing::TempDir dir;
  SyntheticDataSpec spec;
  spec.num_costs = 2;
  spec.episodes = 6;
  spec.episode_length = 40;
  spec.shards = 3;
  write_synthetic_dataset(spec, dir.file("ours"));
  const Dataset original = load_dataset(dir.file("ours"));
  for (Format f : kFormats) {
    const std::string file = dir.file("export" + extension(f)), back = dir.file("back" + extension(f));
    const ExportSummary exported = export_dataset(dir.file("ours"), f, file);
    EXPECT_EQ(exported.transitions, original.data.size);
    EXPECT_EQ(exported.episodes, 6u);
    ImportOptions o;
    o.format = f;
    o.input = file;
    o.out = back;
    o.shards = 3;
    const ImportSummary imported = import_dataset(o);
    EXPECT_TRUE(imported.header_from_file);
    const Dataset again = load_dataset(back);
    EXPECT_EQ(again.data.size, original.data.size);
    EXPECT_EQ(column_digests(again.data), column_digests(original.data));  // every column, bit for bit
    EXPECT_EQ(again.header.task(), original.header.task());
    EXPECT_EQ(again.header.obs_names_size(), original.header.obs_names_size());
    EXPECT_EQ(again.header.provenance().at("source_sha256"), sha256_file(file));
    EXPECT_EQ(again.manifest.shards_size(), 3);
    // The same input exports to the same bytes (no clock in either file).
    export_dataset(dir.file("ours"), f, dir.file("again" + extension(f)));
    EXPECT_EQ(testing::read_bytes(file), testing::read_bytes(dir.file("again" + extension(f))));
  }
}

TEST(Exchange, ImportsAForeignFileComputingTheAugmentedState) {
  testing::TempDir dir;
  for (Format f : kFormats) {
    ForeignFile foreign(/*binary_costs=*/true);
    const std::string file = dir.file("foreign" + extension(f));
    foreign.write(f, file);
    ImportOptions o;
    o.format = f;
    o.input = file;
    o.out = dir.file("imported" + extension(f));
    EXPECT_THAT(testing::error_of([&] { import_dataset(o); }), HasSubstr("--task"));  // no header: a task must be named
    EXPECT_FALSE(fs::exists(o.out));
    o.task = "SafetyPointGoal1";
    o.episode_steps = 4;
    const ImportSummary s = import_dataset(o);
    EXPECT_TRUE(s.binary_costs);
    EXPECT_EQ(s.episodes, 3u);
    const Dataset d = load_dataset(o.out);
    EXPECT_EQ(d.header.task(), "SafetyPointGoal1");
    EXPECT_THAT(d.header.provenance().at("cost_values"), HasSubstr("binary"));
    EXPECT_EQ(d.header.provenance().at("source_sha256"), sha256_file(file));
    for (size_t i = 0; i < d.data.size; ++i) {
      const size_t t = i % 4;
      EXPECT_EQ(d.data.step[i], t);
      EXPECT_EQ(d.data.episode_id[i], i / 4);
      // M is the running maximum of the costs since the episode began, D its increments.
      float m = 0;
      for (size_t j = i - t; j < i; ++j) m = std::max(m, foreign.cost[j]);
      EXPECT_EQ(d.data.max_cost[i], m) << i;
      EXPECT_EQ(d.data.cost_increment[i], std::max(foreign.cost[i] - m, 0.0f)) << i;
    }
    // OmniSafe's done splits into terminal and timeout by --episode-steps; DSRL has both.
    EXPECT_EQ(d.data.terminal[3], f == Format::kOmnisafe ? 0 : 1);
    EXPECT_EQ(d.data.timeout[7], 1);
    EXPECT_THAT(testing::error_of([&] { import_dataset(o); }), HasSubstr("already exists"));
    o.force = true;
    EXPECT_NO_THROW(import_dataset(o));
  }
}

TEST(Exchange, OurTaskNameMustFitTheArrays) {
  testing::TempDir dir;
  ForeignFile().write(Format::kDsrl, dir.file("f.hdf5"));
  ImportOptions o;
  o.input = dir.file("f.hdf5");
  o.out = dir.file("out");
  o.task = "PointGoal";
  EXPECT_THAT(testing::error_of([&] { import_dataset(o); }), HasSubstr("the task has 44 observations"));
  EXPECT_FALSE(fs::exists(o.out));
}

TEST(Exchange, BadInputGivesAClearErrorAndWritesNothing) {
  testing::TempDir dir;
  struct Case {
    std::string name, expected;
    std::function<void(ForeignFile&)> spoil;
    std::function<void(ArraySink&, size_t)> extra = {};
  };
  const std::vector<Case> cases = {
      {"nan", "'costs' row 5 is NaN", [](ForeignFile& f) { f.cost[5] = NAN; }},
      {"never ends", "never ends", [](ForeignFile& f) { f.timeout.back() = 0; }},
      {"not a flag", "'terminals' row 2 is 2", [](ForeignFile& f) { f.terminal[2] = 2; }},
  };
  for (const Case& c : cases) {
    ForeignFile f;
    c.spoil(f);
    const std::string file = dir.file(c.name + ".hdf5");
    f.write(Format::kDsrl, file);
    ImportOptions o;
    o.input = file;
    o.out = dir.file("out-" + c.name);
    o.task = "Foreign";
    const std::string error = testing::error_of([&] { import_dataset(o); });
    EXPECT_THAT(error, HasSubstr(file)) << c.name;
    EXPECT_THAT(error, HasSubstr(c.expected)) << c.name;
    EXPECT_FALSE(fs::exists(o.out)) << c.name;
    EXPECT_FALSE(fs::exists(o.out + ".tmp")) << c.name;
  }
  // Missing keys, mismatched lengths and wrong types, written directly.
  auto write = [&](const std::string& name, Format f, const std::function<void(ArraySink&)>& fill) {
    const std::string path = dir.file(name + extension(f));
    auto sink = create(f, path);
    fill(*sink);
    sink->commit();
    return path;
  };
  const std::vector<float> twelve(12 * 3, 0.5f);
  const std::vector<uint64_t> integers(12 * 3, 1);
  auto base = [&](ArraySink& s, bool dsrl, size_t action_rows) {
    s.add_floats(dsrl ? "observations" : "obs", twelve.data(), {12, 3});
    s.add_floats(dsrl ? "next_observations" : "next_obs", twelve.data(), {12, 3});
    s.add_floats(dsrl ? "actions" : "action", twelve.data(), {action_rows, 2});
  };
  for (const auto& [path, expected] : std::vector<std::pair<std::string, std::string>>{
           {write("missing", Format::kDsrl, [&](ArraySink& s) { base(s, true, 12); }), "missing key 'rewards'"},
           {write("lengths", Format::kOmnisafe, [&](ArraySink& s) { base(s, false, 11); }), "'action' has 11 rows but 'obs' has 12"},
           {write("dtype", Format::kOmnisafe,
                  [&](ArraySink& s) {
                    s.add_integers("obs", integers.data(), {12, 3});
                  }),
            "'obs' has dtype <u8, expected float32"},
           {write("dtype", Format::kDsrl, [&](ArraySink& s) { s.add_integers("observations", integers.data(), {12, 3}); }),
            "'observations' holds integer data, expected float32"},
           {write("shape", Format::kDsrl, [&](ArraySink& s) { s.add_floats("observations", twelve.data(), {36, 0}); }),
            "'observations' is 1-D"}}) {
    ImportOptions o;
    o.format = path.ends_with(".npz") ? Format::kOmnisafe : Format::kDsrl;
    o.input = path;
    o.out = dir.file("out");
    o.task = "Foreign";
    EXPECT_THAT(testing::error_of([&] { import_dataset(o); }), HasSubstr(expected)) << path;
    EXPECT_FALSE(fs::exists(o.out));
  }
  // Files that are not containers at all, or are damaged.
  testing::write_bytes(dir.file("junk.hdf5"), "not hdf5");
  testing::write_bytes(dir.file("junk.npz"), "not a zip");
  ImportOptions o;
  o.out = dir.file("out");
  o.task = "Foreign";
  o.input = dir.file("junk.hdf5");
  EXPECT_THAT(testing::error_of([&] { import_dataset(o); }), HasSubstr("not a readable HDF5 file"));
  o.format = Format::kOmnisafe;
  o.input = dir.file("junk.npz");
  EXPECT_THAT(testing::error_of([&] { import_dataset(o); }), HasSubstr("not a readable npz"));
  ForeignFile().write(Format::kOmnisafe, dir.file("flipped.npz"));
  std::string bytes = testing::read_bytes(dir.file("flipped.npz"));
  bytes[200] ^= 0x40;  // inside the first member's data: its CRC no longer matches
  testing::write_bytes(dir.file("flipped.npz"), bytes);
  o.input = dir.file("flipped.npz");
  EXPECT_THAT(testing::error_of([&] { import_dataset(o); }), HasSubstr("key 'obs' is damaged"));
  EXPECT_FALSE(fs::exists(o.out));
}

TEST(Exchange, Sha256MatchesTheStandardVector) {
  testing::TempDir dir;
  testing::write_bytes(dir.file("abc"), "abc");
  EXPECT_EQ(sha256_file(dir.file("abc")), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

}  // namespace
}  // namespace poce::interop
