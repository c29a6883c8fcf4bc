// npz archives: numpy's .npy members in a zip (Debian's libzip-dev); the .npy header is a
// few lines of text and is written and parsed here.
#include <zip.h>

#include <cstring>
#include <deque>
#include <filesystem>

#include "interop/arrays.h"
#include "shared/error.h"

namespace poce::interop {
namespace {

// One decoded .npy member: its dtype string ('<f4', '|b1', ...), shape and raw bytes.
struct NpyArray {
  std::string descr;
  Shape shape;
  bool fortran_order = false;
  std::string bytes;
  size_t item_size() const { return std::stoul(descr.substr(2)); }
  char kind() const { return descr[1]; }  // f, b, u, i
};

std::string npy_header_value(const std::string& header, const std::string& field) {
  const size_t at = header.find("'" + field + "'");
  if (at == std::string::npos) return "";
  size_t start = header.find(':', at);
  if (start == std::string::npos) return "";
  ++start;
  while (start < header.size() && header[start] == ' ') ++start;
  const char open = header[start];
  const size_t end = open == '(' ? header.find(')', start) + 1 : open == '\'' ? header.find('\'', start + 1) + 1 : header.find(',', start);
  return header.substr(start, end - start);
}

NpyArray parse_npy(const std::string& data, const std::string& where) {
  auto fail = [&](const std::string& what) { return Error(where + ": " + what); };
  if (data.size() < 10 || data.compare(0, 6, "\x93NUMPY") != 0) throw fail("not a .npy array (bad magic)");
  const int major = static_cast<uint8_t>(data[6]);
  size_t header_len = 0, offset = 0;
  if (major == 1) {
    header_len = static_cast<uint8_t>(data[8]) | static_cast<size_t>(static_cast<uint8_t>(data[9])) << 8;
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (data.size() < 12) throw fail("truncated .npy header");
    for (int i = 0; i < 4; ++i) header_len |= static_cast<size_t>(static_cast<uint8_t>(data[8 + i])) << (8 * i);
    offset = 12;
  } else {
    throw fail(".npy version " + std::to_string(major) + " is not supported");
  }
  if (offset + header_len > data.size()) throw fail("truncated .npy header");
  const std::string header = data.substr(offset, header_len);
  NpyArray a;
  a.descr = npy_header_value(header, "descr");
  if (a.descr.size() < 4 || a.descr.front() != '\'') throw fail("unreadable dtype in the .npy header: " + header);
  a.descr = a.descr.substr(1, a.descr.size() - 2);
  if (a.descr[0] == '>' && a.descr.substr(2) != "1") throw fail("dtype " + a.descr + " is big-endian; save it little-endian");
  if (a.descr.size() < 3 || std::string("<|=").find(a.descr[0]) == std::string::npos || std::string("fbui").find(a.descr[1]) == std::string::npos)
    throw fail("dtype " + a.descr + " is not a number or boolean");
  a.fortran_order = npy_header_value(header, "fortran_order").rfind("True", 0) == 0;
  const std::string shape = npy_header_value(header, "shape");
  std::vector<size_t> dims;
  for (size_t i = 1; i < shape.size();) {
    while (i < shape.size() && (shape[i] == ' ' || shape[i] == ',')) ++i;
    if (i >= shape.size() || shape[i] == ')') break;
    size_t used = 0;
    dims.push_back(std::stoull(shape.substr(i), &used));
    i += used;
  }
  if (dims.empty() || dims.size() > 2) throw fail("shape " + shape + " is not 1-D or 2-D");
  a.shape = {dims[0], dims.size() == 2 ? dims[1] : 0};
  const size_t expected = a.shape.rows * a.shape.width() * a.item_size();
  a.bytes = data.substr(offset + header_len);
  if (a.bytes.size() < expected)
    throw fail("truncated: " + std::to_string(a.bytes.size()) + " data bytes for shape " + shape + " of " + a.descr + " (" + std::to_string(expected) + ")");
  a.bytes.resize(expected);
  if (a.fortran_order && a.shape.cols > 1) {  // to row-major
    std::string rows(a.bytes.size(), '\0');
    const size_t w = a.item_size(), R = a.shape.rows, C = a.shape.cols;
    for (size_t r = 0; r < R; ++r)
      for (size_t c = 0; c < C; ++c) std::memcpy(&rows[(r * C + c) * w], &a.bytes[(c * R + r) * w], w);
    a.bytes.swap(rows);
  }
  return a;
}

// Element i of a numeric array as double.
double element(const NpyArray& a, size_t i) {
  const char* p = a.bytes.data() + i * a.item_size();
  auto load = [p](auto value) {
    std::memcpy(&value, p, sizeof value);
    return static_cast<double>(value);
  };
  switch (a.kind()) {
    case 'f': return a.item_size() == 4 ? load(float{}) : load(double{});
    case 'b': return load(uint8_t{});
    case 'u': return a.item_size() == 1 ? load(uint8_t{}) : a.item_size() == 2 ? load(uint16_t{}) : a.item_size() == 4 ? load(uint32_t{}) : load(uint64_t{});
    default: return a.item_size() == 1 ? load(int8_t{}) : a.item_size() == 2 ? load(int16_t{}) : a.item_size() == 4 ? load(int32_t{}) : load(int64_t{});
  }
}

std::string npy_bytes(const std::string& descr, Shape shape, const void* data, size_t item_size) {
  std::string header = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" + std::to_string(shape.rows) +
                       (shape.cols == 0 ? "," : ", " + std::to_string(shape.cols)) + "), }";
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');  // numpy aligns the data to 64 bytes
  header += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  out.append(static_cast<const char*>(data), shape.rows * shape.width() * item_size);
  return out;
}

class NpzSource final : public ArraySource {
 public:
  explicit NpzSource(std::string path) : path_(std::move(path)) {
    if (!std::filesystem::is_regular_file(path_)) throw Error(path_ + ": no such file");
    int code = 0;
    zip_ = zip_open(path_.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code);
    if (!zip_) {
      zip_error_t error;
      zip_error_init_with_code(&error, code);
      const std::string what = zip_error_strerror(&error);
      zip_error_fini(&error);
      throw Error(path_ + ": not a readable npz (zip) archive: " + what);
    }
  }
  ~NpzSource() override { zip_discard(zip_); }
  const std::string& path() const override { return path_; }
  bool has(const std::string& key) const override { return zip_name_locate(zip_, (key + ".npy").c_str(), 0) >= 0; }
  Shape shape(const std::string& key) const override { return member(key).shape; }

  std::vector<float> floats(const std::string& key) const override {
    const NpyArray a = member(key);
    if (a.kind() != 'f') throw fail(key, "has dtype " + a.descr + ", expected float32 or float64");
    std::vector<float> v(a.shape.rows * a.shape.width());
    if (a.item_size() == 4) std::memcpy(v.data(), a.bytes.data(), a.bytes.size());
    else for (size_t i = 0; i < v.size(); ++i) v[i] = static_cast<float>(element(a, i));
    return v;
  }
  std::vector<uint8_t> flags(const std::string& key) const override {
    const NpyArray a = member(key);
    std::vector<uint8_t> v(a.shape.rows * a.shape.width());
    for (size_t i = 0; i < v.size(); ++i) {
      const double x = element(a, i);
      if (x != 0.0 && x != 1.0) throw fail(key, "row " + std::to_string(i / a.shape.width()) + " is " + std::to_string(x) + ", expected 0 or 1");
      v[i] = x != 0.0;
    }
    return v;
  }
  std::vector<uint64_t> integers(const std::string& key) const override {
    const NpyArray a = member(key);
    if (a.kind() != 'u' && a.kind() != 'i') throw fail(key, "has dtype " + a.descr + ", expected integers");
    std::vector<uint64_t> v(a.shape.rows * a.shape.width());
    for (size_t i = 0; i < v.size(); ++i) {
      if (a.kind() == 'u' && a.item_size() == 8) {
        std::memcpy(&v[i], a.bytes.data() + 8 * i, 8);  // exact beyond 2^53
        continue;
      }
      const double x = element(a, i);
      if (x < 0) throw fail(key, "row " + std::to_string(i / a.shape.width()) + " is negative");
      v[i] = static_cast<uint64_t>(x);
    }
    return v;
  }
  std::string text(const std::string& key) const override {
    if (!has(key)) return "";
    const NpyArray a = member(key);
    if (a.descr != "|u1") throw fail(key, "has dtype " + a.descr + ", expected uint8 text");
    return a.bytes;
  }

 private:
  Error fail(const std::string& key, const std::string& what) const { return Error(path_ + ": key '" + key + "' " + what); }
  NpyArray member(const std::string& key) const {
    const std::string name = key + ".npy";
    const zip_int64_t index = zip_name_locate(zip_, name.c_str(), 0);
    if (index < 0) throw fail(key, "is missing");
    zip_stat_t stat;
    zip_stat_init(&stat);
    if (zip_stat_index(zip_, index, 0, &stat) != 0 || !(stat.valid & ZIP_STAT_SIZE)) throw fail(key, "cannot be read: " + std::string(zip_strerror(zip_)));
    zip_file_t* file = zip_fopen_index(zip_, index, 0);
    if (!file) throw fail(key, "cannot be opened: " + std::string(zip_strerror(zip_)));
    std::string data(stat.size, '\0');
    const zip_int64_t got = zip_fread(file, data.data(), data.size());
    char probe;
    const bool at_end = got == static_cast<zip_int64_t>(data.size()) && zip_fread(file, &probe, 1) == 0;  // the CRC is checked at the end
    zip_fclose(file);
    if (!at_end) throw fail(key, "is damaged (short read or CRC mismatch)");
    return parse_npy(data, path_ + ": key '" + key + "'");
  }

  std::string path_;
  zip_t* zip_ = nullptr;
};

class NpzSink final : public ArraySink {
 public:
  NpzSink(std::string path, int64_t mtime) : path_(std::move(path)), tmp_(path_ + ".tmp"), mtime_(mtime) {
    std::filesystem::remove(tmp_);
    int code = 0;
    zip_ = zip_open(tmp_.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &code);
    if (!zip_) throw Error(tmp_ + ": cannot create a zip archive (libzip error " + std::to_string(code) + ")");
  }
  ~NpzSink() override {
    if (zip_) zip_discard(zip_);
    if (!committed_) std::filesystem::remove(tmp_);
  }
  void add_floats(const std::string& key, const float* data, Shape shape) override { add(key, npy_bytes("<f4", shape, data, 4)); }
  void add_flags(const std::string& key, const uint8_t* data, Shape shape) override { add(key, npy_bytes("|b1", shape, data, 1)); }
  void add_integers(const std::string& key, const uint64_t* data, Shape shape) override { add(key, npy_bytes("<u8", shape, data, 8)); }
  void add_text(const std::string& key, const std::string& text) override {
    add(key, npy_bytes("|u1", Shape{text.size(), 0}, text.data(), 1));
  }
  void commit() override {
    const int closed = zip_close(zip_);
    if (closed != 0) throw Error(tmp_ + ": cannot complete the zip archive: " + zip_strerror(zip_));
    zip_ = nullptr;
    std::filesystem::rename(tmp_, path_);
    committed_ = true;
  }

 private:
  void add(const std::string& key, std::string bytes) {
    buffers_.push_back(std::move(bytes));  // libzip reads them at zip_close
    zip_source_t* source = zip_source_buffer(zip_, buffers_.back().data(), buffers_.back().size(), 0);
    const zip_int64_t index = source ? zip_file_add(zip_, (key + ".npy").c_str(), source, ZIP_FL_OVERWRITE) : -1;
    if (index < 0) {
      if (source) zip_source_free(source);
      throw Error(tmp_ + ": cannot add key '" + key + "': " + zip_strerror(zip_));
    }
    zip_set_file_compression(zip_, index, ZIP_CM_STORE, 0);
    zip_file_set_mtime(zip_, index, static_cast<time_t>(mtime_), 0);
  }

  std::string path_, tmp_;
  int64_t mtime_;
  zip_t* zip_ = nullptr;
  std::deque<std::string> buffers_;
  bool committed_ = false;
};

}  // namespace

std::unique_ptr<ArraySource> open_npz(const std::string& path) { return std::make_unique<NpzSource>(path); }
std::unique_ptr<ArraySink> create_npz(const std::string& path, int64_t mtime) { return std::make_unique<NpzSink>(path, mtime); }

}  // namespace poce::interop
