add_executable(shards shards.cc)
target_link_libraries(shards PRIVATE poce_shared CLI11::CLI11)
