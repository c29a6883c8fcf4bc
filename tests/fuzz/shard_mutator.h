#pragma once
// Structure-aware mutation of a shard file (issue 38): the input is split into its frames, one
// record is mutated as a ShardRecord (a field's value, a repeated field's length, a record
// dropped or doubled, or its payload's bytes), and the file is framed again with valid lengths
// and CRCs, so that mutated inputs get past the checksums into the parser and the block, header
// and footer checks. Inputs that do not split into frames are mutated as bytes.
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "shared/crc32c.h"
#include "tests/fuzz/proto_mutator.h"
#include "shared/record_file.h"
#include "poce/shard.pb.h"

namespace poce::fuzz {

struct Frames {
  std::string preamble;
  std::vector<std::string> payloads;
};

inline uint64_t load_le(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline void store_le(std::string& out, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

// The preamble and every payload, or false where the framing does not hold.
inline bool split_frames(const uint8_t* data, size_t size, Frames& out) {
  if (size < kPreambleBytes) return false;
  out.preamble.assign(reinterpret_cast<const char*>(data), kPreambleBytes);
  out.payloads.clear();
  size_t at = kPreambleBytes;
  while (at < size) {
    if (size - at < kFrameOverhead) return false;
    const uint64_t length = load_le(data + at, 8);
    if (length > size - at - kFrameOverhead) return false;
    out.payloads.emplace_back(reinterpret_cast<const char*>(data + at + 12), length);
    at += kFrameOverhead + length;
  }
  return true;
}

// The file again, every length and checksum valid.
inline std::string join_frames(const Frames& frames) {
  std::string out = frames.preamble;
  for (const std::string& payload : frames.payloads) {
    std::string length;
    store_le(length, payload.size(), 8);
    out += length;
    store_le(out, mask_crc(crc32c(length.data(), 8)), 4);
    out += payload;
    store_le(out, mask_crc(crc32c(payload.data(), payload.size())), 4);
  }
  return out;
}

// One protobuf-level change to a record: a numeric field of the block or header set to an edge
// value, a repeated field shortened or lengthened, a count or dimension moved by one.
inline void mutate_record(shard::ShardRecord& record, std::mt19937& rng) {
  const float edges[] = {0.0f, -0.0f, 1.0f, -1.0f, 7.0f, 1e30f, -1e30f, 1.1f, 0.5f, 1e-40f};
  auto pick = [&](size_t n) { return static_cast<int>(rng() % (n ? n : 1)); };
  auto edge = [&] { return edges[pick(sizeof edges / sizeof edges[0])]; };
  if (record.has_block()) {
    shard::TransitionBlock& b = *record.mutable_block();
    google::protobuf::RepeatedField<float>* floats[] = {b.mutable_obs(), b.mutable_max_cost(), b.mutable_action(), b.mutable_reward(),
                                                        b.mutable_cost(), b.mutable_cost_increment(), b.mutable_next_obs(),
                                                        b.mutable_next_max_cost()};
    auto& field = *floats[pick(8)];
    switch (pick(6)) {
      case 0: if (field.size()) field.Set(pick(field.size()), edge()); break;
      case 1: if (field.size()) field.RemoveLast(); break;
      case 2: field.Add(edge()); break;
      case 3: b.set_count(b.count() + (rng() % 2 ? 1 : -1)); break;
      case 4: if (b.step_size()) b.set_step(pick(b.step_size()), static_cast<uint32_t>(rng() % 600)); break;
      default: if (b.episode_id_size()) b.set_episode_id(pick(b.episode_id_size()), b.episode_id(pick(b.episode_id_size())) + rng() % 3); break;
    }
  } else if (record.has_header()) {
    shard::ShardHeader& h = *record.mutable_header();
    switch (pick(7)) {
      case 0: h.set_obs_dim(h.obs_dim() + (rng() % 2 ? 1 : -1)); break;
      case 1: h.set_num_costs(h.num_costs() + (rng() % 2 ? 1 : -1)); break;
      case 2: h.set_shard_index(static_cast<uint32_t>(rng() % 4)); break;
      case 3: h.add_cost_limits(edge()); break;
      case 4: h.set_phi(edge()); break;
      case 5: for (uint32_t j = 0; j < h.action_dim(); ++j) h.add_action_low(edge()), h.add_action_high(edge()); break;
      default: h.set_format_version(static_cast<uint32_t>(rng() % 3)); break;
    }
  } else if (record.has_footer()) {
    shard::ShardFooter& f = *record.mutable_footer();
    switch (pick(3)) {
      case 0: f.set_transitions(f.transitions() + (rng() % 2 ? 1 : -1)); break;
      case 1: f.set_episodes(f.episodes() + (rng() % 2 ? 1 : -1)); break;
      default: f.set_reward_sum(f.reward_sum() + edge()); break;
    }
  }
}

// LLVMFuzzerCustomMutator's work: returns the new size (at most max_size).
inline size_t mutate_shard(uint8_t* data, size_t size, size_t max_size, unsigned seed, ByteMutator bytes) {
  Frames frames;
  std::mt19937 rng(seed);
  if (!split_frames(data, size, frames) || frames.payloads.empty()) return bytes(data, size, max_size);
  const size_t i = rng() % frames.payloads.size();
  std::string& payload = frames.payloads[i];
  switch (rng() % 4) {
    case 0: {  // as a protobuf message
      shard::ShardRecord record;
      if (!record.ParseFromString(payload)) return bytes(data, size, max_size);
      mutate_record(record, rng);
      payload = record.SerializeAsString();
      break;
    }
    case 1: mutate_text_bytes(payload, bytes); break;  // the payload's bytes, then framed again
    case 2: frames.payloads.erase(frames.payloads.begin() + static_cast<long>(i)); break;
    default: frames.payloads.insert(frames.payloads.begin() + static_cast<long>(i), payload); break;
  }
  const std::string out = join_frames(frames);
  if (out.size() > max_size) return bytes(data, size, max_size);
  std::memcpy(data, out.data(), out.size());
  return out.size();
}

}  // namespace poce::fuzz
