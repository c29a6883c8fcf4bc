# Code both binaries use: the shard format, datasets, the RNG, the max-cost augmentation.
add_library(poce_shared STATIC
  crc32c.cc
  record_file.cc
  shard.cc
  dataset.cc
  dataset_stats.cc
  metrics_log.cc
  output_lock.cc
  synthetic_data.cc)
target_include_directories(poce_shared PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(poce_shared PUBLIC poce_proto)
