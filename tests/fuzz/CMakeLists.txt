# libFuzzer build of the shard reader (clang only): scripts/fuzz-reader.sh drives it.
add_executable(shard_reader_fuzzer shard_reader_fuzz.cc)
target_link_libraries(shard_reader_fuzzer PRIVATE poce_shared)
target_compile_options(shard_reader_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(shard_reader_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
# The same target mutated through the structure-aware mutator (valid frames and CRCs).
add_executable(shard_reader_structured_fuzzer shard_reader_fuzz.cc)
target_compile_definitions(shard_reader_structured_fuzzer PRIVATE POCE_STRUCTURED_MUTATOR)
target_link_libraries(shard_reader_structured_fuzzer PRIVATE poce_shared)
target_compile_options(shard_reader_structured_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(shard_reader_structured_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
