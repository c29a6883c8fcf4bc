#include "shared/dataset.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <google/protobuf/text_format.h>
#include <map>
#include <memory>
#include <sstream>

#include "shared/crc32c.h"
#include "shared/parallel.h"

namespace poce {
namespace fs = std::filesystem;

std::string shard_file_name(uint32_t index, uint32_t count) {
  char name[64];
  std::snprintf(name, sizeof name, "shard-%05u-of-%05u%s", index, count, kShardSuffix);
  return name;
}

std::vector<std::string> list_shard_files(const std::string& dir) {
  if (!fs::is_directory(dir)) throw Error(dir + ": not a dataset directory");
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.is_regular_file() && entry.path().extension() == kShardSuffix) files.push_back(entry.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

uint32_t file_crc32c(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (!file) throw Error(path + ": cannot open");
  constexpr size_t kChunk = 1 << 20;
  std::unique_ptr<char[]> buffer(new char[kChunk]);  // not zero-filled: it is overwritten at once
  uint32_t crc = 0;
  size_t n;
  while ((n = std::fread(buffer.get(), 1, kChunk, file)) > 0) crc = crc32c_extend(crc, buffer.get(), n);
  std::fclose(file);
  return crc;
}

void check_same_dataset(const ShardHeader& a, const ShardHeader& b, const std::string& path) {
  auto differ = [&](const char* field) { return Error(path + ": header field '" + field + "' differs from the other shards'"); };
  if (a.task() != b.task()) throw differ("task");
  if (a.obs_dim() != b.obs_dim()) throw differ("obs_dim");
  if (a.action_dim() != b.action_dim()) throw differ("action_dim");
  if (a.num_costs() != b.num_costs()) throw differ("num_costs");
  if (a.phi() != b.phi()) throw differ("phi");
  if (a.dataset_seed() != b.dataset_seed()) throw differ("dataset_seed");
  if (a.shard_count() != b.shard_count()) throw differ("shard_count");
}

namespace {

// Reads a shard to its footer, checking every record; returns its header and footer.
std::pair<ShardHeader, ShardFooter> read_through(const std::string& path) {
  ShardReader reader(path);
  while (reader.next_block()) {
  }
  return {reader.header(), reader.footer()};
}

}  // namespace

DatasetManifest write_manifest(const std::string& dir) {
  const std::vector<std::string> files = list_shard_files(dir);
  if (files.empty()) throw Error(dir + ": no " + std::string(kShardSuffix) + " files to list");
  DatasetManifest manifest;
  ShardHeader first;
  std::map<uint32_t, std::string> by_index;
  for (const std::string& path : files) {
    const auto [header, footer] = read_through(path);
    if (by_index.empty()) first = header;
    check_same_dataset(first, header, path);
    if (!by_index.emplace(header.shard_index(), path).second)
      throw Error(path + ": shard_index " + std::to_string(header.shard_index()) + " also in " +
                  by_index[header.shard_index()]);
    ShardEntry* entry = manifest.add_shards();
    entry->set_file(fs::path(path).filename().string());
    entry->set_size_bytes(fs::file_size(path));
    entry->set_transitions(footer.transitions());
    entry->set_episodes(footer.episodes());
    entry->set_crc32c(file_crc32c(path));
    entry->set_shard_index(header.shard_index());
    manifest.set_transitions(manifest.transitions() + footer.transitions());
    manifest.set_episodes(manifest.episodes() + footer.episodes());
  }
  if (by_index.size() != first.shard_count())
    throw Error(dir + ": " + std::to_string(by_index.size()) + " shards present, the headers say " +
                std::to_string(first.shard_count()) + " (missing shards?)");
  manifest.set_format_version(kFormatVersion);
  manifest.set_task(first.task());
  manifest.set_obs_dim(first.obs_dim());
  manifest.set_action_dim(first.action_dim());
  manifest.set_num_costs(first.num_costs());
  manifest.set_phi(first.phi());
  manifest.set_dataset_seed(first.dataset_seed());
  manifest.set_shard_count(first.shard_count());
  std::string text;
  google::protobuf::TextFormat::PrintToString(manifest, &text);
  write_file_atomically((fs::path(dir) / kManifestName).string(), text);
  return manifest;
}

DatasetManifest read_manifest(const std::string& dir) {
  if (!fs::is_directory(dir)) throw Error(dir + ": not a dataset directory");
  const std::string path = (fs::path(dir) / kManifestName).string();
  std::ifstream in(path);
  if (!in) throw Error(path + ": missing (run `shards manifest " + dir + "` to write it)");
  std::stringstream text;
  text << in.rdbuf();
  DatasetManifest manifest;
  if (!google::protobuf::TextFormat::ParseFromString(text.str(), &manifest))
    throw Error(path + ": does not parse as a DatasetManifest");
  if (manifest.format_version() != kFormatVersion)
    throw Error(path + ": format_version " + std::to_string(manifest.format_version()) + ", this reader reads version " +
                std::to_string(kFormatVersion));
  return manifest;
}

namespace {

// Cross-checks the manifest against the directory listing; returns the paths it names.
std::vector<std::string> manifest_paths(const std::string& dir, const DatasetManifest& manifest) {
  const std::string manifest_path = (fs::path(dir) / kManifestName).string();
  std::vector<std::string> listed;
  for (const ShardEntry& entry : manifest.shards()) {
    const std::string path = (fs::path(dir) / entry.file()).string();
    if (!fs::exists(path)) throw Error(manifest_path + ": lists " + entry.file() + ", which does not exist");
    if (fs::file_size(path) != entry.size_bytes())
      throw Error(path + ": " + std::to_string(fs::file_size(path)) + " bytes, the manifest says " +
                  std::to_string(entry.size_bytes()));
    listed.push_back(fs::path(path).filename().string());
  }
  for (const std::string& path : list_shard_files(dir)) {
    const std::string name = fs::path(path).filename().string();
    if (std::find(listed.begin(), listed.end(), name) == listed.end())
      throw Error(path + ": missing from " + manifest_path + " (rewrite it with `shards manifest " + dir + "`)");
  }
  if (manifest.shards_size() == 0) throw Error(manifest_path + ": lists no shards");
  std::vector<std::string> paths;
  for (const ShardEntry& entry : manifest.shards()) paths.push_back((fs::path(dir) / entry.file()).string());
  return paths;
}

void check_footer_against_entry(const std::string& path, const ShardFooter& footer, const ShardEntry& entry) {
  if (footer.transitions() != entry.transitions() || footer.episodes() != entry.episodes())
    throw Error(path + ": footer counts (" + std::to_string(footer.transitions()) + " transitions, " +
                std::to_string(footer.episodes()) + " episodes) differ from the manifest's (" +
                std::to_string(entry.transitions()) + ", " + std::to_string(entry.episodes()) + ")");
}

}  // namespace

Dataset load_dataset(const std::string& dir) {
  Dataset dataset;
  dataset.manifest = read_manifest(dir);
  const std::vector<std::string> paths = manifest_paths(dir, dataset.manifest);
  if (paths.empty()) throw Error(std::string(dir) + "/" + kManifestName + ": lists no shards");
  dataset.header = ShardReader(paths[0]).header();
  dataset.data = empty_arrays_for(dataset.header);
  dataset.data.resize(dataset.manifest.transitions());
  std::vector<size_t> first_row{0};  // shard i's rows start where the manifest's counts say
  for (const ShardEntry& entry : dataset.manifest.shards()) first_row.push_back(first_row.back() + entry.transitions());
  if (first_row.back() != dataset.manifest.transitions())
    throw Error(std::string(dir) + "/" + kManifestName + ": its shards' transitions sum to " + std::to_string(first_row.back()) +
                ", not the manifest's total " + std::to_string(dataset.manifest.transitions()));
  parallel_for(paths.size(), [&](size_t i) {
    ShardReader reader(paths[i]);
    check_same_dataset(dataset.header, reader.header(), paths[i]);
    size_t row = first_row[i];
    while (const TransitionBlock* block = reader.next_block()) {
      if (row + block->count() > first_row[i + 1])
        throw Error(paths[i] + ": holds more transitions than its manifest entry (" + std::to_string(first_row[i + 1] - first_row[i]) + ")");
      dataset.data.put(row, *block);
      row += block->count();
    }
    check_footer_against_entry(paths[i], reader.footer(), dataset.manifest.shards(i));
  });
  return dataset;
}

std::pair<ShardHeader, TransitionArrays> load_path(const std::string& path) {
  if (fs::is_directory(path)) {
    Dataset d = load_dataset(path);
    return {d.header, std::move(d.data)};
  }
  LoadedShard s = load_shard(path);
  return {s.header, std::move(s.data)};
}

std::vector<std::string> shard_paths(const std::string& path) {
  if (!fs::is_directory(path)) return {path};
  return manifest_paths(path, read_manifest(path));
}

std::string verify_path(const std::string& path) {
  if (!fs::is_directory(path)) {
    const auto [header, footer] = read_through(path);
    return path + ": OK, " + std::to_string(footer.transitions()) + " transitions, " +
           std::to_string(footer.episodes()) + " episodes";
  }
  const DatasetManifest manifest = read_manifest(path);
  const std::vector<std::string> paths = manifest_paths(path, manifest);
  ShardHeader first;
  for (size_t i = 0; i < paths.size(); ++i) {
    const auto [header, footer] = read_through(paths[i]);
    if (i == 0) first = header;
    check_same_dataset(first, header, paths[i]);
    check_footer_against_entry(paths[i], footer, manifest.shards(i));
    if (file_crc32c(paths[i]) != manifest.shards(i).crc32c())
      throw Error(paths[i] + ": whole-file CRC32C differs from the manifest's");
  }
  return path + ": OK, " + std::to_string(paths.size()) + " shards, " + std::to_string(manifest.transitions()) +
         " transitions, " + std::to_string(manifest.episodes()) + " episodes";
}

}  // namespace poce
