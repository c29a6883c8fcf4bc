#include "nn/checkpoint.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>

#include <fstream>
#include <sstream>

#include "shared/crc32c.h"
#include "shared/error.h"
#include "shared/record_file.h"

namespace poce::nn {
namespace {

// A checkpoint file is the serialized message followed by its masked CRC32C.
constexpr size_t kCrcBytes = 4;

void copy_in(const google::protobuf::RepeatedField<float>& from, Vector<float>& to, const std::string& what) {
  if (from.size() != to.size())
    throw Error("checkpoint entry '" + what + "' has " + std::to_string(from.size()) + " values, the network has " +
                std::to_string(to.size()));
  std::copy(from.begin(), from.end(), to.data());
}

}  // namespace

void save_checksummed(const std::string& path, const google::protobuf::Message& message, const std::string& what) {
  std::string bytes;
  {  // deterministic: maps in key order, so equal messages are equal files
    google::protobuf::io::StringOutputStream stream(&bytes);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    if (!message.SerializeToCodedStream(&coded)) throw Error(path + ": cannot serialise the " + what);
  }
  const uint32_t crc = mask_crc(crc32c(bytes.data(), bytes.size()));
  for (size_t i = 0; i < kCrcBytes; ++i) bytes.push_back(static_cast<char>(crc >> (8 * i)));
  write_file_atomically(path, bytes);
}

void load_checksummed(const std::string& path, google::protobuf::Message& message, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open " + what);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string bytes = buffer.str();
  if (bytes.size() < kCrcBytes) throw Error(path + ": truncated " + what);
  uint32_t stored = 0;
  for (size_t i = 0; i < kCrcBytes; ++i) stored |= static_cast<uint32_t>(static_cast<uint8_t>(bytes[bytes.size() - kCrcBytes + i])) << (8 * i);
  if (mask_crc(crc32c(bytes.data(), bytes.size() - kCrcBytes)) != stored) throw Error(path + ": " + what + " checksum mismatch (corrupt or truncated)");
  if (!message.ParseFromArray(bytes.data(), static_cast<int>(bytes.size() - kCrcBytes))) throw Error(path + ": does not parse as a " + what);
}

void save_checkpoint(const std::string& path, const Checkpoint& checkpoint) {
  Checkpoint c = checkpoint;
  c.set_format_version(kCheckpointVersion);
  save_checksummed(path, c, "checkpoint");
}

Checkpoint load_checkpoint(const std::string& path) {
  Checkpoint c;
  load_checksummed(path, c, "checkpoint");
  if (c.format_version() != kCheckpointVersion)
    throw Error(path + ": checkpoint format version " + std::to_string(c.format_version()) + ", this build reads " +
                std::to_string(kCheckpointVersion));
  return c;
}

void put_tensor(Checkpoint& c, const std::string& name, const Vector<float>& values) {
  auto* t = c.add_tensors();
  t->set_name(name);
  t->mutable_values()->Add(values.data(), values.data() + values.size());
}

void put_adam(Checkpoint& c, const std::string& name, const Adam<float>& adam) {
  auto* a = c.add_optimisers();
  a->set_name(name);
  a->set_step(adam.step);
  a->mutable_m()->Add(adam.m.data(), adam.m.data() + adam.m.size());
  a->mutable_v()->Add(adam.v.data(), adam.v.data() + adam.v.size());
}

void put_rng(Checkpoint& c, const Rng& rng) {
  c.clear_rng_state();
  for (uint64_t word : rng.state()) c.add_rng_state(word);
}

void get_tensor(const Checkpoint& c, const std::string& name, Vector<float>& values) {
  for (const auto& t : c.tensors())
    if (t.name() == name) return copy_in(t.values(), values, name);
  throw Error("checkpoint has no tensor '" + name + "'");
}

void get_adam(const Checkpoint& c, const std::string& name, Adam<float>& adam) {
  for (const auto& a : c.optimisers()) {
    if (a.name() != name) continue;
    copy_in(a.m(), adam.m, name + ".m");
    copy_in(a.v(), adam.v, name + ".v");
    adam.step = a.step();
    return;
  }
  throw Error("checkpoint has no optimiser state '" + name + "'");
}

void get_rng(const Checkpoint& c, Rng& rng) {
  if (c.rng_state_size() != 4) throw Error("checkpoint rng_state has " + std::to_string(c.rng_state_size()) + " words, expected 4");
  Rng::State s;
  for (int i = 0; i < 4; ++i) s[i] = c.rng_state(i);
  rng.set_state(s);
}

}  // namespace poce::nn
