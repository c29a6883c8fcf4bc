// Shard write and read throughput for 1M PointGoal-sized transitions (44 obs values), with
// raw fwrite/fread/memcpy of the same bytes as the reference, measured in the same run.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <memory>
#include <filesystem>
#include <unistd.h>

#include "bench/bench_util.h"
#include "shared/huge_pages.h"
#include "shared/synthetic_data.h"

using namespace poce;

int main(int argc, char** argv) {
  CLI::App app{"Shard I/O throughput against raw file I/O"};
  uint32_t transitions = 1000000;
  int repeats = 3;
  std::string dir = std::filesystem::temp_directory_path() / "poce_shard_bench";
  app.add_option("--transitions", transitions, "Transitions to write and read")->capture_default_str();
  app.add_option("--repeats", repeats, "Timed repetitions (median reported)")->capture_default_str();
  app.add_option("--dir", dir, "Scratch directory")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  std::filesystem::create_directories(dir);
  SyntheticDataSpec spec;
  spec.obs_dim = 44;
  spec.episode_length = 1000;
  spec.episodes = (transitions + 999) / 1000;
  spec.shards = 1;
  const std::string source = dir + "/source.shard", path = dir + "/bench.shard", raw = dir + "/raw.bin";
  write_synthetic_shard(spec, 0, source);
  const LoadedShard loaded = load_shard(source);
  const TransitionArrays& data = loaded.data;

  const double write_s = bench::median_seconds(repeats, [&] {
    ShardWriter writer(path, loaded.header);
    for (size_t i = 0; i < data.size; ++i) writer.add(data.row(i));
    writer.close();
  });
  const size_t bytes = std::filesystem::file_size(path);
  std::vector<char> buffer(bytes), copy(bytes);
  {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (std::fread(buffer.data(), 1, bytes, f) != bytes) return 1;
    std::fclose(f);
  }
  const double raw_write_s = bench::median_seconds(repeats, [&] {
    std::FILE* f = std::fopen(raw.c_str(), "wb");
    for (size_t off = 0; off < bytes; off += 1 << 20) std::fwrite(buffer.data() + off, 1, std::min<size_t>(1 << 20, bytes - off), f);
    std::fflush(f);
    ::fsync(fileno(f));
    std::fclose(f);
  });
  // Readers that return new arrays pay for first-touching fresh memory, so each is compared with
  // a raw fread into the same kind of buffer. Cold: the file's pages are dropped from the page cache before each read (no root needed).
  auto evict = [](const std::string& file) {
    std::FILE* f = std::fopen(file.c_str(), "rb");
    ::posix_fadvise(fileno(f), 0, 0, POSIX_FADV_DONTNEED);
    std::fclose(f);
  };
  auto raw_read = [&](char* into) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    for (size_t off = 0; off < bytes; off += 1 << 20) std::fread(into + off, 1, std::min<size_t>(1 << 20, bytes - off), f);
    std::fclose(f);
  };
  auto stream = [&] {
    ShardReader reader(path);
    while (reader.next_block()) {
    }
  };
  auto bulk = [&] { LoadedShard again = load_shard(path); };
  auto cold = [&](auto body) { return [&, body] { evict(path); body(); }; };
  auto raw_fresh = [&] { std::unique_ptr<char[]> fresh(new char[bytes]); raw_read(fresh.get()); };
  // The loader asks for huge pages (shared/huge_pages.h); so does this reference.
  auto raw_fresh_huge = [&] {
    const size_t rounded = (bytes + (2u << 20) - 1) & ~size_t((2u << 20) - 1);
    std::unique_ptr<char, decltype(&std::free)> fresh(static_cast<char*>(std::aligned_alloc(2u << 20, rounded)), &std::free);
    advise_huge_pages(fresh.get(), rounded);
    raw_read(fresh.get());
  };

  struct Row { const char* name; double seconds; double reference; };
  const double hot_raw = bench::median_seconds(repeats, [&] { raw_read(buffer.data()); });
  const double hot_raw_fresh = bench::median_seconds(repeats, raw_fresh);
  const double hot_raw_huge = bench::median_seconds(repeats, raw_fresh_huge);
  const double cold_raw_fresh = bench::median_seconds(repeats, cold(raw_fresh));
  const double cold_raw_huge = bench::median_seconds(repeats, cold(raw_fresh_huge));
  const double cold_raw = bench::median_seconds(repeats, cold([&] { raw_read(buffer.data()); }));
  const std::vector<Row> rows = {
      {"write: shard writer (+ fsync)", write_s, raw_write_s},
      {"write: raw fwrite (+ fsync)", raw_write_s, raw_write_s},
      {"hot read: raw fread, reused buffer", hot_raw, hot_raw},
      {"hot read: shard streaming blocks", bench::median_seconds(repeats, stream), hot_raw},
      {"hot read: raw fread, new buffer", hot_raw_fresh, hot_raw_fresh},
      {"hot read: raw fread, new huge-page buf", hot_raw_huge, hot_raw_huge},
      {"hot read: shard bulk into arrays", bench::median_seconds(repeats, bulk), hot_raw_huge},
      {"cold read: raw fread, reused buffer", cold_raw, cold_raw},
      {"cold read: shard streaming blocks", bench::median_seconds(repeats, cold(stream)), cold_raw},
      {"cold read: raw fread, new buffer", cold_raw_fresh, cold_raw_fresh},
      {"cold read: raw fread, new huge-page buf", cold_raw_huge, cold_raw_huge},
      {"cold read: shard bulk into arrays", bench::median_seconds(repeats, cold(bulk)), cold_raw_huge},
      {"memcpy, reused buffers", bench::median_seconds(repeats, [&] { std::memcpy(copy.data(), buffer.data(), bytes); }), hot_raw},
  };

  const double mb = bytes / 1e6;
  std::printf("%zu transitions, obs %u, %.1f MB on disk (%.1f bytes/transition), median of %d\n", data.size,
              spec.obs_dim, mb, double(bytes) / data.size, repeats);
  std::printf("%-38s %9s %14s %16s\n", "operation", "MB/s", "transitions/s", "vs raw (same kind)");
  for (const Row& r : rows)
    std::printf("%-38s %9.0f %14.3g %15.2fx\n", r.name, mb / r.seconds, data.size / r.seconds, r.reference / r.seconds);
  const double worst = std::min(rows[8].reference / rows[8].seconds, rows[11].reference / rows[11].seconds);
  std::printf("goal: reading at >= 0.50x raw file-read speed (cold, both readers): %s (%.2fx)\n",
              worst >= 0.5 ? "met" : "NOT met", worst);
  std::filesystem::remove_all(dir);
  return 0;
}
