#pragma once
// A shard file's records, to be altered and written back framed with valid checksums: how the
// tests and the readers' corpus make shards whose damage only the contract checks catch.
#include <string>
#include <string_view>
#include <vector>

#include "shared/record_file.h"
#include "shared/shard.h"

namespace poce::testing {

inline std::vector<shard::ShardRecord> records_of(const std::string& path) {
  RecordReader reader(path);
  std::vector<shard::ShardRecord> records;
  std::string_view payload;
  while (reader.next(&payload)) records.emplace_back().ParseFromArray(payload.data(), static_cast<int>(payload.size()));
  return records;
}

inline void write_records(const std::string& path, const std::vector<shard::ShardRecord>& records) {
  RecordWriter writer(path);
  for (const auto& r : records) writer.write(r.SerializeAsString());
  writer.commit();
}

}  // namespace poce::testing
