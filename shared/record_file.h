#pragma once
// Framed record files (the TFRecord framing behind a magic and a format version).
// Writers write NAME.tmp and rename it to NAME only when complete.
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>

#include "shared/error.h"

namespace poce {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
// Closed on every path, including a constructor that throws.
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

inline constexpr std::string_view kShardMagic = "POCESHRD";
inline constexpr uint32_t kFormatVersion = 1;
inline constexpr size_t kPreambleBytes = 12;    // magic + version
inline constexpr size_t kFrameOverhead = 16;    // length, its CRC, payload CRC

// Writes `contents` to `path` through a temporary file and a rename.
void write_file_atomically(const std::string& path, std::string_view contents);

class RecordWriter {
 public:
  // Opens `path`.tmp and writes the preamble.
  explicit RecordWriter(std::string path, uint32_t version = kFormatVersion);
  ~RecordWriter();  // removes the temporary file unless commit() ran
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;

  void write(std::string_view payload);
  // Flushes, syncs and renames the temporary file to its final name.
  void commit();

  const std::string& path() const { return path_; }
  uint64_t bytes_written() const { return bytes_; }
  uint32_t file_crc() const { return file_crc_; }  // unmasked CRC32C of every byte so far

 private:
  void put(const void* data, size_t size);

  std::string path_;
  std::string tmp_path_;
  FilePtr file_;
  uint64_t bytes_ = 0;
  uint32_t file_crc_ = 0;
};

class RecordReader {
 public:
  // Opens `path` and checks magic and format version.
  explicit RecordReader(std::string path);
  RecordReader(const RecordReader&) = delete;
  RecordReader& operator=(const RecordReader&) = delete;

  // Reads the next payload; false at a clean end of file. The view stays valid until the
  // next call (the buffer is reused, and never zero-filled: first-touching pages is slow).
  bool next(std::string_view* payload);

  // An error naming the file, the last record read and its byte offset.
  Error error(const std::string& what) const { return record_error(path_, record_index_, record_offset_, what); }

  const std::string& path() const { return path_; }
  uint32_t version() const { return version_; }
  uint64_t file_size() const { return file_size_; }
  // Unmasked CRC32C of every byte read so far: the whole file's once next() returned false.
  uint32_t file_crc() const { return file_crc_; }

 private:
  void read_exact(void* data, size_t size, const char* what);

  std::string path_;
  FilePtr file_;
  uint64_t file_size_ = 0;
  uint64_t offset_ = 0;
  uint32_t file_crc_ = 0;
  uint32_t version_ = 0;
  std::unique_ptr<char[]> buffer_;
  size_t buffer_size_ = 0;
  long long record_index_ = -1;
  uint64_t record_offset_ = 0;
};

}  // namespace poce
