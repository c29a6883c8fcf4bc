#pragma once
// Reading and writing checkpoints (proto/poce/checkpoint.proto), through a temporary file.
#include <string>

#include "poce/checkpoint.pb.h"
#include "shared/rng.h"
#include "nn/optim.h"

namespace poce::nn {

using checkpoint::Checkpoint;
inline constexpr uint32_t kCheckpointVersion = 1;

// A protobuf message followed by its masked CRC32C, written through a temporary file; the
// loader names `what` and the path when the file is missing, truncated, damaged or unparsable.
void save_checksummed(const std::string& path, const google::protobuf::Message& message, const std::string& what);
void load_checksummed(const std::string& path, google::protobuf::Message& message, const std::string& what);

void save_checkpoint(const std::string& path, const Checkpoint& checkpoint);
Checkpoint load_checkpoint(const std::string& path);

void put_tensor(Checkpoint& c, const std::string& name, const Vector<float>& values);
void put_adam(Checkpoint& c, const std::string& name, const Adam<float>& adam);
void put_rng(Checkpoint& c, const Rng& rng);
// These throw naming the checkpoint entry when it is missing or has the wrong size.
void get_tensor(const Checkpoint& c, const std::string& name, Vector<float>& values);
void get_adam(const Checkpoint& c, const std::string& name, Adam<float>& adam);
void get_rng(const Checkpoint& c, Rng& rng);

// Visitors for an algorithm's list of (name, parameters, optimiser or nullptr): one writes
// each entry into the checkpoint, the other reads it back.
inline auto checkpoint_writer(Checkpoint& c) {
  return [&c](const std::string& name, const Vector<float>& params, const Adam<float>* adam) {
    put_tensor(c, name, params);
    if (adam) put_adam(c, name, *adam);
  };
}
inline auto checkpoint_reader(const Checkpoint& c) {
  return [&c](const std::string& name, Vector<float>& params, Adam<float>* adam) {
    get_tensor(c, name, params);
    if (adam) get_adam(c, name, *adam);
  };
}

}  // namespace poce::nn
