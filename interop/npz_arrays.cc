// npz archives: numpy's .npy members in a zip (Debian's libzip-dev); the .npy header is a
// few lines of text and is written and parsed here.
#include <zip.h>

#include <charconv>
#include <cstring>
#include <deque>
#include <filesystem>

#include "interop/arrays.h"
#include "shared/error.h"
#include "shared/huge_pages.h"

namespace poce::interop {
namespace {

// A .npy member's header: its dtype string ('<f4', '|b1', ...) and shape.
struct NpyHeader {
  std::string descr;
  Shape shape;
  bool fortran_order = false;
  size_t item_size = 0;  // parsed from descr: 4 or 8 for floats, 1 for booleans, 1, 2, 4 or 8 for integers
  char kind() const { return descr[1]; }  // f, b, u, i
  size_t data_bytes() const { return shape_bytes(shape, item_size); }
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

NpyHeader parse_npy_header(const std::string& header, const std::string& where) {
  auto fail = [&](const std::string& what) { return Error(where + ": " + what); };
  NpyHeader a;
  a.descr = npy_header_value(header, "descr");
  if (a.descr.size() < 4 || a.descr.front() != '\'') throw fail("unreadable dtype in the .npy header: " + header);
  a.descr = a.descr.substr(1, a.descr.size() - 2);
  if (a.descr[0] == '>' && a.descr.substr(2) != "1") throw fail("dtype " + a.descr + " is big-endian; save it little-endian");
  if (a.descr.size() < 3 || std::string("<|=>").find(a.descr[0]) == std::string::npos || std::string("fbui").find(a.descr[1]) == std::string::npos)
    throw fail("dtype " + a.descr + " is not a number or boolean");
  const std::string width = a.descr.substr(2);
  const char kind = a.descr[1];
  if (kind == 'f' ? width != "4" && width != "8" : kind == 'b' ? width != "1" : width != "1" && width != "2" && width != "4" && width != "8")
    throw fail("dtype " + a.descr + " is not a width this reader reads (float32/64, bool, 8- to 64-bit integers)");
  a.item_size = static_cast<size_t>(width[0] - '0');
  a.fortran_order = npy_header_value(header, "fortran_order").rfind("True", 0) == 0;
  const std::string shape = npy_header_value(header, "shape");
  std::vector<size_t> dims;
  for (size_t i = 1; i < shape.size();) {
    while (i < shape.size() && (shape[i] == ' ' || shape[i] == ',')) ++i;
    if (i >= shape.size() || shape[i] == ')') break;
    size_t dim = 0;
    const auto [end, error] = std::from_chars(shape.data() + i, shape.data() + shape.size(), dim);
    if (error != std::errc() || end == shape.data() + i) throw fail("shape " + shape + " is not a tuple of sizes");
    dims.push_back(dim);
    i = static_cast<size_t>(end - shape.data());
  }
  if (dims.empty() || dims.size() > 2) throw fail("shape " + shape + " is not 1-D or 2-D");
  a.shape = {dims[0], dims.size() == 2 ? dims[1] : 0};
  return a;
}

// Element i of raw little-endian data of dtype `h`, as double.
double element(const NpyHeader& h, const char* data, size_t i) {
  const char* p = data + i * h.item_size;
  auto load = [p](auto value) {
    std::memcpy(&value, p, sizeof value);
    return static_cast<double>(value);
  };
  const size_t w = h.item_size;
  switch (h.kind()) {
    case 'f': return w == 4 ? load(float{}) : load(double{});
    case 'b': return load(uint8_t{});
    case 'u': return w == 1 ? load(uint8_t{}) : w == 2 ? load(uint16_t{}) : w == 4 ? load(uint32_t{}) : load(uint64_t{});
    default: return w == 1 ? load(int8_t{}) : w == 2 ? load(int16_t{}) : w == 4 ? load(int32_t{}) : load(int64_t{});
  }
}

// The .npy preamble and header for an array; numpy aligns the data that follows to 64 bytes.
std::string npy_header(const std::string& descr, Shape shape) {
  std::string header = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" + std::to_string(shape.rows) +
                       (shape.cols == 0 ? "," : ", " + std::to_string(shape.cols)) + "), }";
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  return out + header;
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
  Shape shape(const std::string& key) const override { return Member(*this, key).header.shape; }

  std::vector<float> floats(const std::string& key) const override {
    Member m(*this, key);
    if (m.header.kind() != 'f') throw fail(key, "has dtype " + m.header.descr + ", expected float32 or float64");
    return m.read<float>("<f4", [](double x) { return static_cast<float>(x); });
  }
  std::vector<uint8_t> flags(const std::string& key) const override {
    Member m(*this, key);
    const size_t width = m.header.shape.width();
    size_t i = 0;
    return m.read<uint8_t>("", [&](double x) {
      if (x != 0.0 && x != 1.0) throw fail(key, "row " + std::to_string(i / width) + " is " + std::to_string(x) + ", expected 0 or 1");
      ++i;
      return static_cast<uint8_t>(x != 0.0);
    });
  }
  std::vector<uint64_t> integers(const std::string& key) const override {
    Member m(*this, key);
    if (m.header.kind() != 'u' && m.header.kind() != 'i') throw fail(key, "has dtype " + m.header.descr + ", expected integers");
    const size_t width = m.header.shape.width();
    size_t i = 0;
    return m.read<uint64_t>("<u8", [&](double x) {
      if (x < 0) throw fail(key, "row " + std::to_string(i / width) + " is negative");
      ++i;
      return static_cast<uint64_t>(x);
    });
  }
  std::string text(const std::string& key) const override {
    if (!has(key)) return "";
    Member m(*this, key);
    if (m.header.descr != "|u1") throw fail(key, "has dtype " + m.header.descr + ", expected uint8 text");
    const std::vector<uint8_t> bytes = m.read<uint8_t>("|u1", [](double x) { return static_cast<uint8_t>(x); });
    return {bytes.begin(), bytes.end()};
  }

 private:
  Error fail(const std::string& key, const std::string& what) const { return Error(path_ + ": key '" + key + "' " + what); }

  // One open member: its header is read on opening, its data streamed by read().
  struct Member {
    const NpzSource& source;
    std::string key;
    // Owned by a member, not the destructor: a constructor that throws closes it too.
    std::unique_ptr<zip_file_t, int (*)(zip_file_t*)> file{nullptr, zip_fclose};
    NpyHeader header;

    Member(const NpzSource& s, const std::string& k) : source(s), key(k) {
      const zip_int64_t index = zip_name_locate(s.zip_, (key + ".npy").c_str(), 0);
      if (index < 0) throw s.fail(key, "is missing");
      zip_stat_t stat;
      zip_stat_init(&stat);
      if (zip_stat_index(s.zip_, index, 0, &stat) != 0 || !(stat.valid & ZIP_STAT_SIZE) || !(stat.valid & ZIP_STAT_COMP_SIZE))
        throw s.fail(key, "has no size in the archive's directory");
      if (stat.size / kMaxInflateRatio > stat.comp_size + kInflateSlack)
        throw s.fail(key, "claims " + std::to_string(stat.size) + " bytes uncompressed from " + std::to_string(stat.comp_size) +
                              " stored, beyond what deflate can inflate (a damaged or crafted archive)");
      file.reset(zip_fopen_index(s.zip_, index, 0));
      if (!file) throw s.fail(key, "cannot be opened: " + std::string(zip_strerror(s.zip_)));
      if (stat.size < 10) throw s.fail(key, "is " + std::to_string(stat.size) + " bytes, too short for a .npy array");
      std::string preamble = bytes(10);
      if (preamble.compare(0, 6, "\x93NUMPY") != 0) throw s.fail(key, "is not a .npy array (bad magic)");
      const int major = static_cast<uint8_t>(preamble[6]);
      size_t length = static_cast<uint8_t>(preamble[8]) | static_cast<size_t>(static_cast<uint8_t>(preamble[9])) << 8;
      if (major == 2 || major == 3) {
        preamble += bytes(2);
        for (int i = 2; i < 4; ++i) length |= static_cast<size_t>(static_cast<uint8_t>(preamble[8 + i])) << (8 * i);
      } else if (major != 1) {
        throw s.fail(key, "has .npy version " + std::to_string(major) + ", which is not supported");
      }
      if (length > stat.size - preamble.size())
        throw s.fail(key, "declares a .npy header of " + std::to_string(length) + " bytes in a member of " + std::to_string(stat.size));
      header = parse_npy_header(bytes(length), s.path_ + ": key '" + key + "'");
      const size_t held = stat.size - preamble.size() - length;
      if (header.data_bytes() != held)
        throw s.fail(key, "declares shape " + header.shape.text() + " of " + header.descr + ", " +
                              (header.data_bytes() == SIZE_MAX ? std::string("more bytes than fit in memory") : std::to_string(header.data_bytes()) + " bytes") +
                              ", but the member holds " + std::to_string(held) + " bytes of data");
    }
    std::string bytes(size_t n) {
      std::string out(n, '\0');
      if (n > 0 && zip_fread(file.get(), out.data(), n) != static_cast<zip_int64_t>(n)) throw source.fail(key, "is truncated or damaged");
      return out;
    }
    // The data as T: read straight into place when the dtype is `direct`, else converted
    // element by element with `convert`. The CRC is checked when the member ends.
    template <typename T, typename Convert>
    std::vector<T> read(const std::string& direct, Convert convert) {
      const size_t n = header.shape.rows * header.shape.width();
      std::vector<T> out = huge_vector<T>(n);
      if (header.descr == direct && !(header.fortran_order && header.shape.cols > 1)) {
        if (n > 0 && zip_fread(file.get(), out.data(), n * sizeof(T)) != static_cast<zip_int64_t>(n * sizeof(T))) throw source.fail(key, "is truncated or damaged");
      } else {
        const std::string raw = bytes(header.data_bytes());
        const size_t rows = header.shape.rows, cols = header.shape.width();
        for (size_t i = 0; i < n; ++i) {  // Fortran order: element (r, c) sits at c * rows + r
          const size_t from = header.fortran_order ? (i % cols) * rows + i / cols : i;
          out[i] = convert(element(header, raw.data(), from));
        }
      }
      char probe;
      if (zip_fread(file.get(), &probe, 1) != 0) throw source.fail(key, "is damaged (CRC mismatch or data beyond its shape)");
      return out;
    }
  };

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
  void add_floats(const std::string& key, const float* data, Shape shape) override { add(key, "<f4", shape, data, 4); }
  void add_flags(const std::string& key, const uint8_t* data, Shape shape) override { add(key, "|b1", shape, data, 1); }
  void add_integers(const std::string& key, const uint64_t* data, Shape shape) override { add(key, "<u8", shape, data, 8); }
  void add_text(const std::string& key, const std::string& text) override {
    texts_.push_back(text);
    add(key, "|u1", Shape{text.size(), 0}, texts_.back().data(), 1);
  }
  void commit() override {
    if (headers_.empty()) throw Error(tmp_ + ": an npz archive needs at least one array (libzip writes no file for none)");
    const int closed = zip_close(zip_);
    if (closed != 0) throw Error(tmp_ + ": cannot complete the zip archive: " + zip_strerror(zip_));
    zip_ = nullptr;
    std::filesystem::rename(tmp_, path_);
    committed_ = true;
  }

 private:
  // The member is the header plus the caller's data, without a copy: libzip reads both at zip_close.
  void add(const std::string& key, const std::string& descr, Shape shape, const void* data, size_t item_size) {
    headers_.push_back(npy_header(descr, shape));
    const zip_buffer_fragment_t fragments[2] = {{reinterpret_cast<zip_uint8_t*>(headers_.back().data()), headers_.back().size()},
                                                {static_cast<zip_uint8_t*>(const_cast<void*>(data)), shape.rows * shape.width() * item_size}};
    zip_source_t* source = zip_source_buffer_fragment(zip_, fragments, 2, 0);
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
  std::deque<std::string> headers_, texts_;
  bool committed_ = false;
};

}  // namespace

std::unique_ptr<ArraySource> open_npz(const std::string& path) { return std::make_unique<NpzSource>(path); }
std::unique_ptr<ArraySink> create_npz(const std::string& path, int64_t mtime) { return std::make_unique<NpzSink>(path, mtime); }

}  // namespace poce::interop
