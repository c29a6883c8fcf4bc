#pragma once
// Structure-aware mutation of the files the importers read (issue 38): an npz archive or an
// HDF5 file is decoded into its named arrays through interop/arrays.h, one array is changed (a
// value set to an edge, a row or column dropped or added, the array removed, renamed, or
// stored as another type, the poce_header text mutated as a ShardHeader) and the file is
// written again by the same library, so that the input gets past the container's own
// checksums and structure into the importer's checks.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "interop/arrays.h"
#include "poce/shard.pb.h"
#include "shared/error.h"
#include "tests/fuzz/fuzz_input.h"
#include "tests/fuzz/proto_mutator.h"

namespace poce::fuzz {

struct NamedArray {
  enum Kind { kFloats, kIntegers, kFlags, kText } kind = kFloats;
  std::string name;
  interop::Shape shape;
  std::vector<float> floats;
  std::vector<uint64_t> integers;
  std::vector<uint8_t> flags;
  std::string text;
  size_t size() const { return kind == kFloats ? floats.size() : kind == kIntegers ? integers.size() : flags.size(); }
};

// Every name either importer reads (DSRL's and OmniSafe's layouts, extra costs, the header).
inline const std::vector<std::string>& importer_keys() {
  static const std::vector<std::string> keys = {
      "observations", "next_observations", "actions", "rewards", "costs", "costs_1", "terminals", "timeouts", "max_costs",
      "next_max_costs", "cost_increments", "episode_ids", "steps", "obs", "next_obs", "action", "reward", "cost", "cost_1",
      "terminal", "timeout", "done", "max_cost", "next_max_cost", "cost_increment", "episode_id", "step", "poce_header"};
  return keys;
}

inline std::vector<NamedArray> read_arrays(const interop::ArraySource& source) {
  std::vector<NamedArray> arrays;
  for (const std::string& key : importer_keys()) {
    NamedArray a;
    a.name = key;
    try {
      if (key == "poce_header") {
        a.kind = NamedArray::kText;
        a.text = source.text(key);
        if (!a.text.empty()) arrays.push_back(a);
        continue;
      }
      if (!source.has(key)) continue;
      a.shape = source.shape(key);
      try {
        a.floats = source.floats(key);
      } catch (const Error&) {
        try {
          a.kind = NamedArray::kIntegers;
          a.integers = source.integers(key);
        } catch (const Error&) {
          a.kind = NamedArray::kFlags;
          a.flags = source.flags(key);
        }
      }
      arrays.push_back(std::move(a));
    } catch (const Error&) {  // an array neither type reads stays out
    }
  }
  return arrays;
}

inline void write_arrays(interop::ArraySink& sink, const std::vector<NamedArray>& arrays) {
  for (const NamedArray& a : arrays) switch (a.kind) {
      case NamedArray::kFloats: sink.add_floats(a.name, a.floats.data(), a.shape); break;
      case NamedArray::kIntegers: sink.add_integers(a.name, a.integers.data(), a.shape); break;
      case NamedArray::kFlags: sink.add_flags(a.name, a.flags.data(), a.shape); break;
      case NamedArray::kText: sink.add_text(a.name, a.text); break;
    }
  sink.commit();
}

// A row dropped or doubled, or a column dropped or added, keeping the values in step.
inline void reshape(NamedArray& a, std::mt19937& rng) {
  const size_t width = a.shape.width();
  auto apply = [&](auto& v) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    switch (rng() % 3) {
      case 0: if (a.shape.rows) v.resize(v.size() - width), --a.shape.rows; break;
      case 1: {
        const std::vector<T> last(v.end() - static_cast<long>(std::min(width, v.size())), v.end());
        v.insert(v.end(), last.begin(), last.end());
        break;
      }
      default: {  // one column more or fewer
        const size_t new_width = rng() % 2 || width == 1 ? width + 1 : width - 1;
        std::vector<T> out(a.shape.rows * new_width, T{});
        for (size_t r = 0; r < a.shape.rows; ++r)
          for (size_t c = 0; c < std::min(width, new_width); ++c) out[r * new_width + c] = v[r * width + c];
        v = std::move(out);
        a.shape.cols = new_width;
      }
    }
    if (v.size() != a.shape.rows * a.shape.width()) a.shape.rows = v.size() / a.shape.width();
  };
  if (a.kind == NamedArray::kFloats) apply(a.floats);
  else if (a.kind == NamedArray::kIntegers) apply(a.integers);
  else if (a.kind == NamedArray::kFlags) apply(a.flags);
}

// The same values stored as another type.
inline void retype(NamedArray& a, std::mt19937& rng) {
  std::vector<double> values;
  for (size_t i = 0; i < a.size(); ++i)
    values.push_back(a.kind == NamedArray::kFloats ? a.floats[i] : a.kind == NamedArray::kIntegers ? double(a.integers[i]) : a.flags[i]);
  a.floats.clear(), a.integers.clear(), a.flags.clear();
  a.kind = static_cast<NamedArray::Kind>((a.kind + 1 + rng() % 2) % 3);
  for (double x : values) {
    if (a.kind == NamedArray::kFloats) a.floats.push_back(static_cast<float>(x));
    else if (a.kind == NamedArray::kIntegers) a.integers.push_back(std::isfinite(x) && x >= 0 && x < 1e18 ? static_cast<uint64_t>(x) : 0);
    else a.flags.push_back(x != 0);
  }
}

inline void mutate_array(NamedArray& a, std::mt19937& rng, ByteMutator bytes) {
  if (a.kind == NamedArray::kText) {
    shard::ShardHeader header;
    if (rng() % 4 && google::protobuf::TextFormat::ParseFromString(a.text, &header)) {
      mutate_message(header, rng, bytes);
      google::protobuf::TextFormat::PrintToString(header, &a.text);
    } else {
      mutate_text_bytes(a.text, bytes);
    }
    return;
  }
  switch (rng() % 4) {
    case 0: reshape(a, rng); break;
    case 1: retype(a, rng); break;
    default: {  // one value to an edge
      if (!a.size()) break;
      const size_t i = rng() % a.size();
      const float edges[] = {std::nanf(""), INFINITY, -INFINITY, 7.0f, -1.0f, 1e30f, 0.5f, 2.0f, 0.0f, 1.0f};
      if (a.kind == NamedArray::kFloats) a.floats[i] = edges[rng() % 10];
      else if (a.kind == NamedArray::kIntegers) a.integers[i] = detail::edge_integer(a.integers[i], rng);
      else a.flags[i] = !a.flags[i];
    }
  }
}

using ArrayOpener = std::unique_ptr<interop::ArraySource> (*)(const std::string& path);
using ArrayCreator = std::unique_ptr<interop::ArraySink> (*)(const std::string& path);

// LLVMFuzzerCustomMutator's work for a container file (`extension` names its type). Inputs the
// library cannot read are mutated as bytes where `byte_fallback`, else left to a fresh seed.
inline size_t mutate_container(uint8_t* data, size_t size, size_t max_size, unsigned seed, ByteMutator bytes, ArrayOpener open,
                               ArrayCreator create, const std::string& extension, bool byte_fallback) {
  std::mt19937 rng(seed);
  std::vector<NamedArray> arrays;
  try {
    arrays = read_arrays(*open(write_input(data, size, "mutating" + extension)));
  } catch (const Error&) {
  }
  if (arrays.empty() || (byte_fallback && rng() % 8 == 0)) return byte_fallback ? bytes(data, size, max_size) : size;
  const size_t i = rng() % arrays.size();
  switch (rng() % 8) {
    case 0: arrays.erase(arrays.begin() + static_cast<long>(i)); break;
    case 1: {  // stored under another name the importers read
      NamedArray copy = arrays[i];
      copy.name = importer_keys()[rng() % importer_keys().size()];
      std::erase_if(arrays, [&](const NamedArray& a) { return a.name == copy.name; });
      arrays.push_back(std::move(copy));
      break;
    }
    default: mutate_array(arrays[i], rng, bytes);
  }
  const std::string path = scratch_dir() + "/mutated" + extension;
  try {
    write_arrays(*create(path), arrays);
  } catch (const Error&) {
    return size;
  }
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string out = buffer.str();
  if (out.size() > max_size) return size;
  std::memcpy(data, out.data(), out.size());
  return out.size();
}

}  // namespace poce::fuzz
