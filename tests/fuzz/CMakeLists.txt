# libFuzzer build of the shard reader (clang only): scripts/fuzz-reader.sh drives it.
add_executable(shard_reader_fuzzer shard_reader_fuzz.cc)
target_link_libraries(shard_reader_fuzzer PRIVATE poce_shared)
target_compile_options(shard_reader_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(shard_reader_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
