#include "shared/dataset.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <google/protobuf/text_format.h>
#include <google/protobuf/util/message_differencer.h>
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

void check_same_dataset(const google::protobuf::Message& a, const google::protobuf::Message& b, const std::string& path) {
  const google::protobuf::Descriptor* type = a.GetDescriptor();
  if (b.GetDescriptor() != type) throw Error(path + ": its header is a " + b.GetDescriptor()->full_name() + ", not a " + type->full_name());
  google::protobuf::util::MessageDifferencer differ;  // maps compared as maps, floats exactly
  for (int i = 0; i < type->field_count(); ++i) {
    const google::protobuf::FieldDescriptor* field = type->field(i);
    if (std::find(kPerShardHeaderFields.begin(), kPerShardHeaderFields.end(), field->name()) != kPerShardHeaderFields.end()) continue;
    if (!differ.CompareWithFields(a, b, {field}, {field}))
      throw Error(path + ": header field '" + field->name() + "' differs from the other shards'");
  }
}

std::pair<uint64_t, uint64_t> shard_episode_range(uint64_t episodes, uint32_t index, uint32_t count) {
  return {episodes * index / count, episodes * (index + 1) / count};
}

namespace {

// Reads a shard to its footer, checking every record.
void read_through(ShardReader& reader) {
  while (reader.next_block()) {
  }
}

// A standard shard file name must agree with the header's index and count.
void check_file_name(const std::string& path, const ShardHeader& h) {
  const std::string name = fs::path(path).filename().string();
  unsigned index = 0, count = 0;
  char tail = 0;
  if (std::sscanf(name.c_str(), "shard-%5u-of-%5u.shar%c", &index, &count, &tail) == 3 &&
      name != shard_file_name(h.shard_index(), h.shard_count()))
    throw Error(path + ": header says shard_index " + std::to_string(h.shard_index()) + " of shard_count " + std::to_string(h.shard_count()) +
                ", the file name says otherwise (a shard copied over another?)");
}

}  // namespace

DatasetManifest write_manifest(const std::string& dir) {
  const std::vector<std::string> files = list_shard_files(dir);
  if (files.empty()) throw Error(dir + ": no " + std::string(kShardSuffix) + " files to list");
  DatasetManifest manifest;
  ShardHeader first;
  std::map<uint32_t, std::pair<ShardEntry, std::pair<uint64_t, uint64_t>>> by_index;  // entry, first and last episode id
  for (const std::string& path : files) {
    ShardReader reader(path);
    read_through(reader);
    const ShardHeader& header = reader.header();
    if (by_index.empty()) first = header;
    check_same_dataset(first, header, path);
    check_file_name(path, header);
    ShardEntry entry;
    entry.set_file(fs::path(path).filename().string());
    entry.set_size_bytes(fs::file_size(path));
    entry.set_transitions(reader.footer().transitions());
    entry.set_episodes(reader.footer().episodes());
    entry.set_crc32c(reader.file_crc());
    entry.set_shard_index(header.shard_index());
    const auto [it, added] =
        by_index.emplace(header.shard_index(), std::pair{entry, std::pair{reader.checker().first_episode_id(), reader.checker().last_episode_id()}});
    if (!added) throw Error(path + ": shard_index " + std::to_string(header.shard_index()) + " also in " + it->second.first.file());
    manifest.set_transitions(manifest.transitions() + entry.transitions());
    manifest.set_episodes(manifest.episodes() + entry.episodes());
  }
  if (by_index.size() != first.shard_count())
    throw Error(dir + ": " + std::to_string(by_index.size()) + " shards present, the headers say " +
                std::to_string(first.shard_count()) + " (missing shards?)");
  for (const auto& [index, shard] : by_index) {  // in index order
    const auto& [entry, ids] = shard;
    const auto [begin, end] = shard_episode_range(manifest.episodes(), index, first.shard_count());
    if (entry.episodes() != end - begin || ids.first < begin || ids.second >= end)
      throw Error((fs::path(dir) / entry.file()).string() + ": holds " + std::to_string(entry.episodes()) + " episodes with ids " +
                  std::to_string(ids.first) + " to " + std::to_string(ids.second) + "; shard " + std::to_string(index) + " of " +
                  std::to_string(first.shard_count()) + " in a dataset of " + std::to_string(manifest.episodes()) +
                  " episodes must hold ids [" + std::to_string(begin) + ", " + std::to_string(end) + ")");
    *manifest.add_shards() = entry;
  }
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

void write_dataset_atomically(const std::string& dir, bool replace, const std::function<void(const std::string&)>& write_shards) {
  if (fs::exists(dir) && !replace) throw Error(dir + ": already exists (pass --force to replace it)");
  const fs::path tmp = fs::path(dir).string() + ".tmp";
  struct Cleanup {  // the temporary directory goes on every path but the rename
    const fs::path& path;
    bool kept = false;
    ~Cleanup() {
      std::error_code ignored;
      if (!kept) fs::remove_all(path, ignored);
    }
  } cleanup{tmp};
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  write_shards(tmp.string());
  write_manifest(tmp.string());
  if (replace) fs::remove_all(dir);
  fs::rename(tmp, dir);
  cleanup.kept = true;
}

namespace {

// Cross-checks the manifest against the directory listing; returns the paths it names.
std::vector<std::string> manifest_paths(const std::string& dir, const DatasetManifest& manifest) {
  const std::string manifest_path = (fs::path(dir) / kManifestName).string();
  if (manifest.shards_size() == 0) throw Error(manifest_path + ": lists no shards");
  std::vector<std::string> paths;
  for (const ShardEntry& entry : manifest.shards()) {
    const std::string& file = entry.file();
    if (file.empty() || file == "." || file == ".." || file.find('/') != std::string::npos)
      throw Error(manifest_path + ": entry " + std::to_string(paths.size()) + " names file '" + file + "', not a file in " + dir);
    const std::string path = (fs::path(dir) / file).string();
    std::error_code error;  // a name the system refuses (too long, say) is the manifest's fault, not an escaped filesystem_error
    const bool regular = fs::is_regular_file(path, error);
    const uintmax_t size = regular ? fs::file_size(path, error) : 0;
    if (!regular || error)
      throw Error(manifest_path + ": lists " + file + ", which does not exist (or is not a file" + (error ? ": " + error.message() : "") + ")");
    if (size != entry.size_bytes())
      throw Error(path + ": " + std::to_string(size) + " bytes, the manifest says " + std::to_string(entry.size_bytes()));
    paths.push_back(path);
  }
  for (const std::string& path : list_shard_files(dir))
    if (std::find(paths.begin(), paths.end(), path) == paths.end())
      throw Error(path + ": missing from " + manifest_path + " (rewrite it with `shards manifest " + dir + "`)");
  return paths;
}

// The manifest's own fields against the first shard's header and its entries.
void check_manifest(const DatasetManifest& m, const ShardHeader& h, const std::string& manifest_path) {
  auto differ = [&](const char* field, const std::string& ours, const std::string& theirs, const char* source = "the shards' headers") {
    return Error(manifest_path + ": field '" + field + "' is " + ours + ", " + source + " say " + theirs);
  };
  auto check = [&](const char* field, auto ours, auto theirs, const char* source = "the shards' headers") {
    if (ours != theirs) throw differ(field, std::to_string(ours), std::to_string(theirs), source);
  };
  if (m.task() != h.task()) throw differ("task", m.task(), h.task());
  check("obs_dim", m.obs_dim(), h.obs_dim());
  check("action_dim", m.action_dim(), h.action_dim());
  check("num_costs", m.num_costs(), h.num_costs());
  check("phi", m.phi(), h.phi());
  check("dataset_seed", m.dataset_seed(), h.dataset_seed());
  check("shard_count", m.shard_count(), h.shard_count());
  if (static_cast<uint32_t>(m.shards_size()) != m.shard_count())
    throw Error(manifest_path + ": lists " + std::to_string(m.shards_size()) + " shards, its shard_count says " + std::to_string(m.shard_count()));
  uint64_t transitions = 0, episodes = 0;
  for (int i = 0; i < m.shards_size(); ++i) {
    const ShardEntry& entry = m.shards(i);
    if (entry.shard_index() != static_cast<uint32_t>(i))
      throw Error(manifest_path + ": entry " + std::to_string(i) + " (" + entry.file() + ") has shard_index " + std::to_string(entry.shard_index()) +
                  "; entries are in index order");
    transitions += entry.transitions();
    episodes += entry.episodes();
  }
  check("transitions", m.transitions(), transitions, "its entries");
  check("episodes", m.episodes(), episodes, "its entries");
  for (int i = 0; i < m.shards_size(); ++i) {
    const auto [begin, end] = shard_episode_range(m.episodes(), static_cast<uint32_t>(i), m.shard_count());
    if (m.shards(i).episodes() != end - begin)
      throw Error(manifest_path + ": entry " + m.shards(i).file() + " has " + std::to_string(m.shards(i).episodes()) + " episodes; shard " +
                  std::to_string(i) + " of " + std::to_string(m.shard_count()) + " in a dataset of " + std::to_string(m.episodes()) +
                  " episodes holds " + std::to_string(end - begin));
  }
}

}  // namespace

DatasetShards::DatasetShards(const std::string& path) : is_dataset_(fs::is_directory(path)) {
  if (!is_dataset_) {
    paths_ = {path};
    first_ = ShardReader(path).header();
    return;
  }
  manifest_path_ = (fs::path(path) / kManifestName).string();
  manifest_ = read_manifest(path);
  paths_ = manifest_paths(path, manifest_);
  first_ = ShardReader(paths_[0]).header();
  check_manifest(manifest_, first_, manifest_path_);
}

std::unique_ptr<ShardReader> DatasetShards::open(size_t i) const {
  auto reader = std::make_unique<ShardReader>(paths_[i]);
  const ShardHeader& h = reader->header();
  if (!is_dataset_) {
    check_file_name(paths_[i], h);  // a lone shard's name is all that places it in a dataset
    return reader;
  }
  check_same_dataset(first_, h, paths_[i]);
  if (h.shard_index() != i)
    throw Error(paths_[i] + ": header says shard_index " + std::to_string(h.shard_index()) + ", its entry in " + manifest_path_ + " says " +
                std::to_string(i) + " (a shard copied over another?)");
  check_file_name(paths_[i], h);
  const auto [begin, end] = shard_episode_range(manifest_.episodes(), h.shard_index(), h.shard_count());
  reader->expect_episode_ids(begin, end);
  return reader;
}

void DatasetShards::finish(size_t i, const ShardReader& reader) const {
  if (!is_dataset_) return;
  const ShardFooter& footer = reader.footer();
  const ShardEntry& entry = manifest_.shards(static_cast<int>(i));
  if (footer.transitions() != entry.transitions() || footer.episodes() != entry.episodes())
    throw Error(paths_[i] + ": footer counts (" + std::to_string(footer.transitions()) + " transitions, " + std::to_string(footer.episodes()) +
                " episodes) differ from the manifest's (" + std::to_string(entry.transitions()) + ", " + std::to_string(entry.episodes()) + ")");
  if (reader.file_crc() != entry.crc32c())
    throw Error(paths_[i] + ": whole-file CRC32C " + std::to_string(reader.file_crc()) + " differs from the crc32c " + std::to_string(entry.crc32c()) +
                " of its entry in " + manifest_path_);
}

Dataset load_dataset(const std::string& dir) {
  if (!fs::is_directory(dir)) throw Error(dir + ": not a dataset directory");
  const DatasetShards shards(dir);
  Dataset dataset;
  dataset.manifest = shards.manifest();
  dataset.header = shards.header();
  dataset.data = empty_arrays_for(dataset.header);
  dataset.data.resize(dataset.manifest.transitions());
  std::vector<size_t> first_row{0};  // shard i's rows start where the manifest's counts say
  for (const ShardEntry& entry : dataset.manifest.shards()) first_row.push_back(first_row.back() + entry.transitions());
  parallel_for(shards.paths().size(), [&](size_t i) {
    const auto reader = shards.open(i);
    size_t row = first_row[i];
    while (const TransitionBlock* block = reader->next_block()) {
      if (row + block->count() > first_row[i + 1])
        throw Error(shards.paths()[i] + ": holds more transitions than its manifest entry (" + std::to_string(first_row[i + 1] - first_row[i]) + ")");
      dataset.data.put(row, *block);
      row += block->count();
    }
    shards.finish(i, *reader);
  });
  return dataset;
}

uint32_t dataset_digest(const TransitionArrays& data) {
  uint32_t crc = 0;
  for (const auto& [column, column_crc] : column_digests(data)) {
    crc = crc32c_extend(crc, column.data(), column.size());
    crc = crc32c_extend(crc, &column_crc, sizeof column_crc);
  }
  return crc;
}

std::pair<ShardHeader, TransitionArrays> load_path(const std::string& path) {
  if (fs::is_directory(path)) {
    Dataset d = load_dataset(path);
    return {d.header, std::move(d.data)};
  }
  LoadedShard s = load_shard(path);
  return {s.header, std::move(s.data)};
}

std::string verify_path(const std::string& path) {
  const DatasetShards shards(path);
  uint64_t transitions = 0, episodes = 0;
  for (size_t i = 0; i < shards.paths().size(); ++i) {
    const auto reader = shards.open(i);
    read_through(*reader);
    shards.finish(i, *reader);
    transitions += reader->footer().transitions();
    episodes += reader->footer().episodes();
  }
  if (!shards.is_dataset()) return path + ": OK, " + std::to_string(transitions) + " transitions, " + std::to_string(episodes) + " episodes";
  return path + ": OK, " + std::to_string(shards.paths().size()) + " shards, " + std::to_string(transitions) + " transitions, " +
         std::to_string(episodes) + " episodes (manifest, headers, footers, episode ids and file checksums agree)";
}

}  // namespace poce
