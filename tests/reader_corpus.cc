// Writes the readers' shared corpus: a valid synthetic dataset (`valid/`) and one damaged or
// contract-violating copy of it per case, records re-framed with valid checksums and the
// manifest's entries patched to the new bytes, so that the check meant is the one that fires.
// cases.tsv lists NAME, PATH (a dataset directory or a lone shard) and a phrase both readers'
// errors must contain (the field or the rule). tests/reader_corpus_test.py reads each through
// the C++ reader (`shards verify`) and the Python one.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "shared/dataset.h"
#include "shared/record_file.h"
#include "shared/synthetic_data.h"
#include "tests/shard_records.h"

namespace fs = std::filesystem;
using poce::shard::ShardRecord;
using Records = std::vector<ShardRecord>;
using poce::testing::records_of;
using poce::testing::write_records;

namespace {

// The manifest entry of `file` made to match its bytes again (size and whole-file CRC).
void patch_entry(const fs::path& dir, const std::string& file) {
  poce::DatasetManifest m = poce::read_manifest(dir.string());
  for (auto& entry : *m.mutable_shards())
    if (entry.file() == file) {
      entry.set_size_bytes(fs::file_size(dir / file));
      entry.set_crc32c(poce::file_crc32c((dir / file).string()));
    }
  poce::write_file_atomically((dir / poce::kManifestName).string(), m.DebugString());
}

ShardRecord& first_block(Records& r) { return r[1]; }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: reader_corpus OUTDIR\n");
    return 2;
  }
  const fs::path out = argv[1];
  fs::remove_all(out);
  fs::create_directories(out);
  poce::SyntheticDataSpec spec;
  spec.episodes = 4;
  spec.episode_length = 20;
  spec.shards = 2;
  spec.block_size = 8;
  const fs::path valid = out / "valid";
  poce::write_synthetic_dataset(spec, valid.string());
  const std::string shard0 = poce::shard_file_name(0, 2), shard1 = poce::shard_file_name(1, 2);
  std::ofstream cases(out / "cases.tsv");
  cases << "valid\t" << valid.string() << "\t\n";

  // A copy of the dataset whose shard `file`'s records `edit` changes.
  auto records_case = [&](const std::string& name, const std::string& phrase, const std::function<void(Records&)>& edit,
                          const std::string& file = "") {
    const fs::path dir = out / name;
    fs::copy(valid, dir);
    const std::string target = file.empty() ? shard0 : file;
    Records records = records_of((dir / target).string());
    edit(records);
    write_records((dir / target).string(), records);
    patch_entry(dir, target);
    cases << name << "\t" << dir.string() << "\t" << phrase << "\n";
  };
  auto header = [](Records& r) -> poce::ShardHeader& { return *r[0].mutable_header(); };
  auto block = [](Records& r) -> poce::shard::TransitionBlock& { return *first_block(r).mutable_block(); };
  auto footer = [](Records& r) -> poce::ShardFooter& { return *r.back().mutable_footer(); };

  // The header's contract.
  records_case("header-format-version-2", "format_version", [&](Records& r) { header(r).set_format_version(2); });
  records_case("header-phi-1.5", "phi", [&](Records& r) { header(r).set_phi(1.5); });
  records_case("header-task-empty", "task", [&](Records& r) { header(r).clear_task(); });
  records_case("header-obs-names-short", "obs_names", [&](Records& r) { header(r).mutable_obs_names()->RemoveLast(); });
  records_case("header-cost-limit-nan", "cost_limits", [&](Records& r) { header(r).set_cost_limits(0, std::nanf("")); });
  records_case("header-action-range-empty", "action range", [&](Records& r) {
    for (uint32_t j = 0; j < header(r).action_dim(); ++j) header(r).add_action_low(1.0f), header(r).add_action_high(-1.0f);
  });
  records_case("header-shard-index-past-count", "shard_index", [&](Records& r) { header(r).set_shard_index(5); });
  // The rows' contract.
  records_case("cost-1.5", "field 'cost'", [&](Records& r) { block(r).set_cost(3, 1.5f); });
  records_case("cost-negative", "field 'cost'", [&](Records& r) { block(r).set_cost(3, -0.5f); });
  records_case("action-7", "field 'action'", [&](Records& r) {
    for (uint32_t j = 0; j < header(r).action_dim(); ++j) header(r).add_action_low(-1.0f), header(r).add_action_high(1.0f);
    block(r).set_action(2, 7.0f);
  });
  records_case("obs-nan", "field 'obs'", [&](Records& r) { block(r).set_obs(5, std::nanf("")); });
  records_case("reward-count", "field 'reward'", [&](Records& r) { block(r).mutable_reward()->RemoveLast(); });
  records_case("next-obs-chain-broken", "next_obs", [&](Records& r) {
    const int od = static_cast<int>(header(r).obs_dim());
    block(r).set_obs(2 * od, block(r).obs(2 * od) + 0.25f);
  });
  records_case("step-skipped", "step does not follow", [&](Records& r) { block(r).set_step(3, block(r).step(3) + 1); });
  records_case("max-cost-wrong", "max_cost differs", [&](Records& r) { block(r).set_max_cost(2, block(r).max_cost(2) + 0.5f); });
  records_case("cost-increment-wrong", "cost_increment", [&](Records& r) { block(r).set_cost_increment(2, block(r).cost_increment(2) + 0.5f); });
  records_case("episode-id-changes", "changed without a terminal", [&](Records& r) { block(r).set_episode_id(5, 1); });
  records_case("episode-starts-past-0", "start at step 0", [&](Records& r) { block(r).set_step(0, 1); });
  records_case("max-cost-at-start", "max_cost must be 0", [&](Records& r) {
    block(r).set_max_cost(0, 0.1f);
    block(r).set_next_max_cost(0, block(r).next_max_cost(0) + 0.1f);
  });
  records_case("episode-never-ends", "does not end", [&](Records& r) {
    auto& last = *r[r.size() - 2].mutable_block();
    last.set_terminal(last.count() - 1, false), last.set_timeout(last.count() - 1, false);
  });
  records_case("episode-ids-repeat", "must increase", [&](Records& r) {
    for (size_t i = 1; i + 1 < r.size(); ++i)
      for (int j = 0; j < r[i].block().episode_id_size(); ++j)
        if (r[i].block().episode_id(j) == 1) r[i].mutable_block()->set_episode_id(j, 0);
  });
  records_case("episode-ids-outside-range", "outside this shard's range", [&](Records& r) {
    for (size_t i = 1; i + 1 < r.size(); ++i)
      for (int j = 0; j < r[i].block().episode_id_size(); ++j) r[i].mutable_block()->set_episode_id(j, r[i].block().episode_id(j) + 2);
  });
  records_case("block-empty", "count 0", [&](Records& r) { r.insert(r.begin() + 1, ShardRecord())->mutable_block()->set_count(0); });
  // The footer against the records.
  records_case("footer-transitions", "footer transitions", [&](Records& r) { footer(r).set_transitions(footer(r).transitions() + 1); });
  records_case("footer-episodes", "footer episodes", [&](Records& r) { footer(r).set_episodes(footer(r).episodes() + 1); });
  records_case("footer-blocks", "footer blocks", [&](Records& r) { footer(r).set_blocks(footer(r).blocks() + 1); });
  records_case("footer-reward-sum", "footer reward_sum", [&](Records& r) { footer(r).set_reward_sum(footer(r).reward_sum() + 1e-9); });
  records_case("footer-cost-sum", "footer cost_sum", [&](Records& r) { footer(r).set_cost_sum(0, footer(r).cost_sum(0) + 1e-9); });
  records_case("record-after-footer", "follows the footer", [&](Records& r) { r.push_back(r.back()); });
  records_case("footer-missing", "without a footer", [&](Records& r) { r.pop_back(); });
  records_case("second-header", "a second header", [&](Records& r) { r.insert(r.begin() + 1, r[0]); });
  // The dataset's contract: shards that agree, the manifest against them.
  records_case("shards-disagree-cost-limits", "header field 'cost_limits'", [&](Records& r) { header(r).set_cost_limits(0, 0.5f); }, shard1);
  records_case("shards-disagree-action-range", "header field 'action_low'", [&](Records& r) {
    for (uint32_t j = 0; j < header(r).action_dim(); ++j) header(r).add_action_low(-1.0f), header(r).add_action_high(1.0f);
  }, shard1);
  records_case("shard-copied-over-another", "header says shard_index", [&](Records& r) { header(r).set_shard_index(1); });
  auto manifest_case = [&](const std::string& name, const std::string& phrase, const std::function<void(poce::DatasetManifest&, const fs::path&)>& edit) {
    const fs::path dir = out / name;
    fs::copy(valid, dir);
    poce::DatasetManifest m = poce::read_manifest(dir.string());
    edit(m, dir);
    poce::write_file_atomically((dir / poce::kManifestName).string(), m.DebugString());
    cases << name << "\t" << dir.string() << "\t" << phrase << "\n";
  };
  manifest_case("manifest-phi", "field 'phi'", [](poce::DatasetManifest& m, const fs::path&) { m.set_phi(0.25); });
  manifest_case("manifest-transitions", "field 'transitions'", [](poce::DatasetManifest& m, const fs::path&) { m.set_transitions(m.transitions() + 1); });
  manifest_case("manifest-format-version-2", "format_version", [](poce::DatasetManifest& m, const fs::path&) { m.set_format_version(2); });
  manifest_case("manifest-crc", "CRC32C", [](poce::DatasetManifest& m, const fs::path&) { m.mutable_shards(1)->set_crc32c(m.shards(1).crc32c() ^ 1); });
  manifest_case("manifest-size", "the manifest says", [](poce::DatasetManifest& m, const fs::path&) { m.mutable_shards(1)->set_size_bytes(m.shards(1).size_bytes() + 1); });
  manifest_case("manifest-missing-file", "which does not exist", [&](poce::DatasetManifest&, const fs::path& dir) { fs::remove(dir / shard1); });
  manifest_case("manifest-unlisted-shard", "missing from", [&](poce::DatasetManifest&, const fs::path& dir) {
    fs::copy_file(dir / shard1, dir / poce::shard_file_name(2, 3));
  });
  // Damage to the bytes: a flipped payload byte, a cut file.
  manifest_case("byte-flipped", "checksum", [&](poce::DatasetManifest& m, const fs::path& dir) {
    std::fstream f(dir / shard0, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(200);
    char c;
    f.get(c);
    f.seekp(200);
    f.put(static_cast<char>(c ^ 0x40));
    f.close();
    m.mutable_shards(0)->set_crc32c(poce::file_crc32c((dir / shard0).string()));
  });
  manifest_case("truncated", "truncated", [&](poce::DatasetManifest& m, const fs::path& dir) {
    fs::resize_file(dir / shard0, fs::file_size(dir / shard0) - 30);
    m.mutable_shards(0)->set_size_bytes(fs::file_size(dir / shard0));
    m.mutable_shards(0)->set_crc32c(poce::file_crc32c((dir / shard0).string()));
  });
  // A lone shard whose file name and header disagree.
  const fs::path lone = out / "lone-name-disagrees";
  fs::create_directories(lone);
  fs::copy_file(valid / shard0, lone / shard1);
  cases << "lone-name-disagrees\t" << (lone / shard1).string() << "\tthe file name says otherwise\n";
  return 0;
}
