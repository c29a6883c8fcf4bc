#pragma once
// What the fuzz targets share: the input written to a per-process file (the readers work on
// files) and the small synthetic dataset the seeds and the manifest target are made from.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <google/protobuf/stubs/logging.h>

#include "shared/synthetic_data.h"

namespace poce::fuzz {

// Protobuf logs every text it fails to parse; at thousands of inputs a second that is noise.
inline const bool kProtobufQuiet = (google::protobuf::SetLogHandler(nullptr), true);

// A directory of this process's own under /tmp (targets may run side by side).
inline const std::string& scratch_dir() {
  static const std::string dir = [] {
    const std::string d = "/tmp/poce_fuzz_" + std::to_string(::getpid());
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

using ByteMutator = size_t (*)(uint8_t* data, size_t size, size_t max_size);

// A string's bytes through libFuzzer's byte mutation (at most 64 bytes longer).
inline void mutate_text_bytes(std::string& text, ByteMutator bytes) {
  const size_t size = text.size();
  text.resize(size + 64);
  text.resize(bytes(reinterpret_cast<uint8_t*>(text.data()), size, text.size()));
}

// Writes the input to scratch_dir()/NAME and returns that path.
inline std::string write_input(const uint8_t* data, size_t size, const std::string& name) {
  const std::string path = scratch_dir() + "/" + name;
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (!file) std::abort();
  std::fwrite(data, 1, size, file);
  std::fclose(file);
  return path;
}

inline SyntheticDataSpec seed_dataset_spec() {
  SyntheticDataSpec spec;
  spec.episodes = 4;
  spec.episode_length = 20;
  spec.shards = 2;
  spec.block_size = 16;
  return spec;
}

}  // namespace poce::fuzz
