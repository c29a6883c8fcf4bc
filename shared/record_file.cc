#include "shared/record_file.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <sys/stat.h>
#include <unistd.h>

#include "shared/crc32c.h"

namespace poce {
namespace {

std::string system_error(const std::string& path, const std::string& what) {
  return path + ": " + what + ": " + std::strerror(errno);
}

void store_le(uint8_t* out, uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out[i] = static_cast<uint8_t>(value >> (8 * i));
}
uint64_t load_le(const uint8_t* in, int bytes) {
  uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) value |= static_cast<uint64_t>(in[i]) << (8 * i);
  return value;
}

void flush_sync_close(std::FILE* file, const std::string& path) {
  if (std::fflush(file) != 0) throw Error(system_error(path, "cannot flush"));
  if (::fsync(fileno(file)) != 0) throw Error(system_error(path, "cannot sync"));
  if (std::fclose(file) != 0) throw Error(system_error(path, "cannot close"));
}

constexpr size_t kIoBuffer = 1 << 20;

}  // namespace

void write_file_atomically(const std::string& path, std::string_view contents) {
  // Its own temporary name: processes writing the same file at once (array tasks that each
  // finish a dataset's last shard and write its manifest) never rename each other's.
  const std::string tmp = path + "." + std::to_string(::getpid()) + ".tmp";
  std::FILE* file = std::fopen(tmp.c_str(), "wb");
  if (!file) throw Error(system_error(tmp, "cannot create"));
  if (std::fwrite(contents.data(), 1, contents.size(), file) != contents.size()) {
    std::fclose(file);
    std::remove(tmp.c_str());
    throw Error(system_error(tmp, "cannot write"));
  }
  flush_sync_close(file, tmp);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw Error(system_error(path, "cannot rename into place"));
}

RecordWriter::RecordWriter(std::string path, uint32_t version) : path_(std::move(path)), tmp_path_(path_ + ".tmp") {
  file_.reset(std::fopen(tmp_path_.c_str(), "wb"));
  if (!file_) throw Error(system_error(tmp_path_, "cannot create"));
  std::setvbuf(file_.get(), nullptr, _IOFBF, kIoBuffer);
  uint8_t version_bytes[4];
  store_le(version_bytes, version, 4);
  try {
    put(kShardMagic.data(), kShardMagic.size());
    put(version_bytes, 4);
  } catch (...) {
    file_.reset();
    std::remove(tmp_path_.c_str());
    throw;
  }
}

RecordWriter::~RecordWriter() {
  if (file_) {
    file_.reset();
    std::remove(tmp_path_.c_str());
  }
}

void RecordWriter::put(const void* data, size_t size) {
  if (std::fwrite(data, 1, size, file_.get()) != size) throw Error(system_error(tmp_path_, "cannot write"));
  bytes_ += size;
  file_crc_ = crc32c_extend(file_crc_, data, size);
}

void RecordWriter::write(std::string_view payload) {
  if (!file_) throw Error(path_ + ": write after commit");
  uint8_t length[8], length_crc[4], payload_crc[4];
  store_le(length, payload.size(), 8);
  store_le(length_crc, mask_crc(crc32c(length, 8)), 4);
  store_le(payload_crc, mask_crc(crc32c(payload.data(), payload.size())), 4);
  put(length, 8);
  put(length_crc, 4);
  put(payload.data(), payload.size());
  put(payload_crc, 4);
}

void RecordWriter::commit() {
  if (!file_) throw Error(path_ + ": committed twice");
  std::FILE* file = file_.release();
  try {
    flush_sync_close(file, tmp_path_);
  } catch (...) {
    std::remove(tmp_path_.c_str());
    throw;
  }
  if (std::rename(tmp_path_.c_str(), path_.c_str()) != 0) throw Error(system_error(path_, "cannot rename into place"));
}

RecordReader::RecordReader(std::string path) : path_(std::move(path)) {
  file_.reset(std::fopen(path_.c_str(), "rb"));
  if (!file_) throw Error(system_error(path_, "cannot open"));
  std::setvbuf(file_.get(), nullptr, _IOFBF, kIoBuffer);
  struct stat info {};
  if (::fstat(fileno(file_.get()), &info) != 0) throw Error(system_error(path_, "cannot stat"));
  if (!S_ISREG(info.st_mode)) throw Error(path_ + ": not a regular file");
  file_size_ = static_cast<uint64_t>(info.st_size);
  if (file_size_ < kPreambleBytes)
    throw Error(path_ + ": " + std::to_string(file_size_) + " bytes is too short for a shard (truncated?)");
  uint8_t preamble[kPreambleBytes];
  read_exact(preamble, kPreambleBytes, "preamble");
  file_crc_ = crc32c(preamble, kPreambleBytes);
  if (std::memcmp(preamble, kShardMagic.data(), kShardMagic.size()) != 0)
    throw Error(path_ + ": byte 0: wrong magic, not a POCE shard file");
  version_ = static_cast<uint32_t>(load_le(preamble + 8, 4));
  if (version_ != kFormatVersion)
    throw Error(path_ + ": byte 8: format version " + std::to_string(version_) + ", this reader reads version " +
                std::to_string(kFormatVersion));
}

void RecordReader::read_exact(void* data, size_t size, const char* what) {
  if (std::fread(data, 1, size, file_.get()) != size)
    throw record_error(path_, record_index_, record_offset_, std::string("truncated inside the ") + what);
  offset_ += size;
}

bool RecordReader::next(std::string_view* payload) {
  if (offset_ == file_size_) return false;
  ++record_index_;
  record_offset_ = offset_;
  if (file_size_ - offset_ < kFrameOverhead) throw error("truncated: " + std::to_string(file_size_ - offset_) +
                                                        " bytes left, less than a record frame");
  uint8_t header[12];
  read_exact(header, 12, "length field");
  const uint64_t length = load_le(header, 8);
  if (mask_crc(crc32c(header, 8)) != static_cast<uint32_t>(load_le(header + 8, 4)))
    throw error("length checksum mismatch (corrupt length field)");
  file_crc_ = crc32c_extend(file_crc_, header, 12);
  if (length > file_size_ - offset_ - 4)
    throw error("truncated: record of " + std::to_string(length) + " bytes, only " +
                std::to_string(file_size_ - offset_ - 4) + " left");
  if (length > buffer_size_) {
    buffer_size_ = std::max<size_t>(length, 2 * buffer_size_);
    buffer_.reset(new char[buffer_size_]);
  }
  read_exact(buffer_.get(), length, "payload");
  uint8_t crc_bytes[4];
  read_exact(crc_bytes, 4, "payload checksum");
  const uint32_t payload_crc = crc32c(buffer_.get(), length);
  if (mask_crc(payload_crc) != static_cast<uint32_t>(load_le(crc_bytes, 4)))
    throw error("payload checksum mismatch (corrupt data)");
  file_crc_ = crc32c_extend(crc32c_combine(file_crc_, payload_crc, length), crc_bytes, 4);  // the payload is not read twice
  *payload = std::string_view(buffer_.get(), length);
  return true;
}

}  // namespace poce
