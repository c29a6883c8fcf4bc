// HDF5 containers through the HDF5 C library (Debian's libhdf5-dev).
#include <hdf5.h>
#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "interop/arrays.h"
#include "shared/error.h"
#include "shared/huge_pages.h"
#include "shared/parallel.h"

namespace poce::interop {
namespace {

// An HDF5 identifier closed by its own close function on every path.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(Handle&& other) noexcept : id_(other.id_), close_(other.close_) { other.id_ = -1; }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// HDF5 prints its own error stack unless told not to; our messages say what went wrong.
void silence_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

// Raw chunks hold the data's own bytes, which are the little-endian file types' bytes.
static_assert(std::endian::native == std::endian::little);

constexpr int kGzipLevel = 4;      // D4RL's files; gzip, not the disk, bounds HDF5 exchange
constexpr size_t kChunkBytes = 1 << 18;
constexpr size_t kChunksPerBatch = 64;  // compressed chunks held in memory at once
constexpr size_t kMaxChunkBytes = size_t{64} << 20;  // a chunk beyond this and beyond its dataset is crafted (h5py writes <= 1 MiB)

hid_t open_file(const std::string& path) {
  silence_hdf5();
  if (!std::filesystem::is_regular_file(path)) throw Error(path + ": no such file");
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw Error(path + ": not a readable HDF5 file");
  return f;
}

class Hdf5Source final : public ArraySource {
 public:
  explicit Hdf5Source(std::string path) : path_(std::move(path)), file_(open_file(path_), H5Fclose) {}
  const std::string& path() const override { return path_; }
  bool has(const std::string& key) const override { return H5Lexists(file_.get(), key.c_str(), H5P_DEFAULT) > 0; }

  Shape shape(const std::string& key) const override {
    Handle d = open(key);
    Handle space(H5Dget_space(d.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 1 || rank > 2) throw fail(key, "has " + std::to_string(rank) + " dimensions, expected 1 or 2");
    hsize_t dims[2] = {0, 0};
    H5Sget_simple_extent_dims(space.get(), dims, nullptr);
    const Shape s{static_cast<size_t>(dims[0]), rank == 2 ? static_cast<size_t>(dims[1]) : 0};
    check_extent_against_storage(d, s, key);
    return s;
  }

  std::vector<float> floats(const std::string& key) const override {
    const Shape s = shape(key);
    Handle d = open(key);
    if (type_class(d) != H5T_FLOAT) throw fail(key, "holds " + class_name(type_class(d)) + " data, expected float32 or float64");
    std::vector<float> v = huge_vector<float>(s.rows * s.width());
    if (!read_chunks_in_parallel(d, H5T_IEEE_F32LE, v.data(), s, sizeof(float), key)) read(d, H5T_NATIVE_FLOAT, v.data(), key);
    return v;
  }

  std::vector<uint8_t> flags(const std::string& key) const override {
    const Shape s = shape(key);
    Handle d = open(key);
    const size_t n = s.rows * s.width();
    std::vector<uint8_t> v(n);
    const H5T_class_t c = type_class(d);
    if (c == H5T_ENUM) {  // h5py's bool: an int8 enum {FALSE, TRUE}
      Handle file_type(H5Dget_type(d.get()), H5Tclose);
      if (H5Tget_size(file_type.get()) != 1) throw fail(key, "is an enum wider than a byte, expected booleans");
      Handle memory(H5Tget_native_type(file_type.get(), H5T_DIR_ASCEND), H5Tclose);
      read(d, memory.get(), v.data(), key);
    } else if (c == H5T_INTEGER || c == H5T_FLOAT) {
      std::vector<double> raw(n);
      read(d, H5T_NATIVE_DOUBLE, raw.data(), key);
      for (size_t i = 0; i < n; ++i) {
        if (raw[i] != 0.0 && raw[i] != 1.0) throw fail(key, "row " + std::to_string(i / s.width()) + " is " + std::to_string(raw[i]) + ", expected 0 or 1");
        v[i] = raw[i] != 0.0;
      }
      return v;
    } else {
      throw fail(key, "holds " + class_name(c) + " data, expected booleans");
    }
    for (size_t i = 0; i < n; ++i)
      if (v[i] > 1) throw fail(key, "row " + std::to_string(i / s.width()) + " is " + std::to_string(v[i]) + ", expected 0 or 1");
    return v;
  }

  std::vector<uint64_t> integers(const std::string& key) const override {
    const Shape s = shape(key);
    Handle d = open(key);
    if (type_class(d) != H5T_INTEGER) throw fail(key, "holds " + class_name(type_class(d)) + " data, expected integers");
    Handle file_type(H5Dget_type(d.get()), H5Tclose);
    std::vector<uint64_t> v = huge_vector<uint64_t>(s.rows * s.width());
    if (H5Tget_sign(file_type.get()) == H5T_SGN_NONE) {
      read(d, H5T_NATIVE_UINT64, v.data(), key);
    } else {
      std::vector<int64_t> raw(v.size());
      read(d, H5T_NATIVE_INT64, raw.data(), key);
      for (size_t i = 0; i < raw.size(); ++i) {
        if (raw[i] < 0) throw fail(key, "row " + std::to_string(i / s.width()) + " is negative");
        v[i] = static_cast<uint64_t>(raw[i]);
      }
    }
    return v;
  }

  std::string text(const std::string& key) const override {
    if (H5Aexists(file_.get(), key.c_str()) <= 0) return "";
    Handle a(H5Aopen(file_.get(), key.c_str(), H5P_DEFAULT), H5Aclose);
    Handle type(H5Aget_type(a.get()), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_STRING) throw Error(path_ + ": attribute '" + key + "' is not a string");
    if (H5Tis_variable_str(type.get()) > 0) {
      Handle memory(H5Tcopy(H5T_C_S1), H5Tclose);
      H5Tset_size(memory.get(), H5T_VARIABLE);
      H5Tset_cset(memory.get(), H5Tget_cset(type.get()));
      char* value = nullptr;
      if (H5Aread(a.get(), memory.get(), &value) < 0 || !value) throw Error(path_ + ": attribute '" + key + "' cannot be read");
      std::string s(value);
      H5free_memory(value);
      return s;
    }
    std::string s(H5Tget_size(type.get()), '\0');
    if (H5Aread(a.get(), type.get(), s.data()) < 0) throw Error(path_ + ": attribute '" + key + "' cannot be read");
    return s.substr(0, s.find('\0'));
  }

 private:
  Error fail(const std::string& key, const std::string& what) const { return Error(path_ + ": key '" + key + "' " + what); }
  Handle open(const std::string& key) const {
    if (!has(key)) throw fail(key, "is missing");
    Handle d(H5Dopen2(file_.get(), key.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.ok()) throw fail(key, "is not a dataset");
    return d;
  }
  // The type's class where it is one of the standard IEEE floats, standard integers or an
  // enum over a standard byte; H5T_NO_CLASS for any other (libhdf5 1.10 converts a crafted
  // float layout past its buffer).
  static H5T_class_t type_class(const Handle& d) {
    Handle t(H5Dget_type(d.get()), H5Tclose);
    const H5T_class_t c = H5Tget_class(t.get());
    auto one_of = [](hid_t type, std::initializer_list<hid_t> standard) {
      return std::any_of(standard.begin(), standard.end(), [type](hid_t s) { return H5Tequal(type, s) > 0; });
    };
    const std::initializer_list<hid_t> integers = {H5T_STD_I8LE,  H5T_STD_I16LE, H5T_STD_I32LE, H5T_STD_I64LE, H5T_STD_U8LE,  H5T_STD_U16LE,
                                                   H5T_STD_U32LE, H5T_STD_U64LE, H5T_STD_I8BE,  H5T_STD_I16BE, H5T_STD_I32BE, H5T_STD_I64BE,
                                                   H5T_STD_U8BE,  H5T_STD_U16BE, H5T_STD_U32BE, H5T_STD_U64BE};
    if (c == H5T_FLOAT) return one_of(t.get(), {H5T_IEEE_F32LE, H5T_IEEE_F64LE, H5T_IEEE_F32BE, H5T_IEEE_F64BE}) ? c : H5T_NO_CLASS;
    if (c == H5T_INTEGER) return one_of(t.get(), integers) ? c : H5T_NO_CLASS;
    if (c == H5T_ENUM) {
      Handle base(H5Tget_super(t.get()), H5Tclose);
      return one_of(base.get(), {H5T_STD_I8LE, H5T_STD_U8LE, H5T_STD_I8BE, H5T_STD_U8BE}) ? c : H5T_NO_CLASS;
    }
    return c;
  }
  static std::string class_name(H5T_class_t c) {
    switch (c) {
      case H5T_INTEGER: return "integer";
      case H5T_FLOAT: return "floating-point";
      case H5T_STRING: return "string";
      case H5T_ENUM: return "enum";
      case H5T_COMPOUND: return "compound";
      default: return "non-standard or non-numeric";
    }
  }
  // A gzip-chunked dataset of `file_type` whose chunks span whole rows: its chunks read in
  // order and inflated on every core into `out` (zero-filled); false, reading nothing, for
  // any other layout, which HDF5 then reads itself.
  bool read_chunks_in_parallel(const Handle& d, hid_t file_type, void* out, Shape s, size_t item_size, const std::string& key) const {
    Handle type(H5Dget_type(d.get()), H5Tclose);
    Handle dcpl(H5Dget_create_plist(d.get()), H5Pclose);
    if (H5Tequal(type.get(), file_type) <= 0 || H5Pget_layout(dcpl.get()) != H5D_CHUNKED || H5Pget_nfilters(dcpl.get()) != 1) return false;
    unsigned flags = 0, values[8], config = 0;
    size_t value_count = 8;
    char name[64];
    if (H5Pget_filter2(dcpl.get(), 0, &flags, &value_count, values, sizeof name, name, &config) != H5Z_FILTER_DEFLATE) return false;
    hsize_t chunk[2] = {0, 0};
    const int rank = H5Pget_chunk(dcpl.get(), 2, chunk);
    if (rank != (s.cols == 0 ? 1 : 2) || (rank == 2 && chunk[1] != s.width()) || chunk[0] == 0) return false;
    const size_t chunk_rows = chunk[0], row_bytes = s.width() * item_size, chunk_bytes = chunk_rows * row_bytes;
    const size_t chunks = (s.rows + chunk_rows - 1) / chunk_rows;
    std::vector<std::vector<Bytef>> packed(std::min(chunks, kChunksPerBatch));
    std::vector<uint32_t> masks(packed.size());
    std::atomic<bool> damaged{false};
    for (size_t first = 0; first < chunks; first += kChunksPerBatch) {
      const size_t count = std::min(kChunksPerBatch, chunks - first);
      for (size_t j = 0; j < count; ++j) {
        const hsize_t offset[2] = {(first + j) * chunk_rows, 0};
        hsize_t stored = 0;
        if (H5Dget_chunk_storage_size(d.get(), offset, &stored) < 0) stored = 0;  // never written: the fill value 0
        packed[j].resize(stored);
        if (stored > 0 && H5Dread_chunk(d.get(), H5P_DEFAULT, offset, &masks[j], packed[j].data()) < 0)
          throw fail(key, "chunk at row " + std::to_string(offset[0]) + " cannot be read (damaged file)");
      }
      parallel_for(count, [&](size_t j) {
        if (packed[j].empty()) return;
        const size_t c = first + j, rows = std::min(chunk_rows, s.rows - c * chunk_rows);
        Bytef* target = static_cast<Bytef*>(out) + c * chunk_bytes;
        std::vector<Bytef> edge;
        if (rows < chunk_rows) edge.resize(chunk_bytes);
        Bytef* into = rows < chunk_rows ? edge.data() : target;
        uLongf length = chunk_bytes;
        if (masks[j] & 1) {  // the filter was skipped for this chunk: stored as is
          if (packed[j].size() != chunk_bytes) damaged = true;
          else std::memcpy(into, packed[j].data(), chunk_bytes);
        } else if (uncompress(into, &length, packed[j].data(), packed[j].size()) != Z_OK || length != chunk_bytes) {
          damaged = true;
        }
        if (rows < chunk_rows && !damaged) std::memcpy(target, edge.data(), rows * row_bytes);
      });
      if (damaged) throw fail(key, "holds a chunk that does not inflate (damaged file)");
    }
    return true;
  }

  // A dataset's extent must fit the bytes it stores (inflated, when filtered): a crafted
  // extent is refused before memory is allocated for it.
  void check_extent_against_storage(const Handle& d, Shape s, const std::string& key) const {
    Handle type(H5Dget_type(d.get()), H5Tclose);
    Handle dcpl(H5Dget_create_plist(d.get()), H5Pclose);
    const size_t claimed = shape_bytes(s, H5Tget_size(type.get()));
    const size_t stored = H5Dget_storage_size(d.get());
    const bool filtered = H5Pget_nfilters(dcpl.get()) > 0;
    if (H5Pget_layout(dcpl.get()) == H5D_CHUNKED) {  // libhdf5 1.10 reads past its buffer for a crafted chunk far wider than the data
      hsize_t chunk[2] = {0, 0};
      const int rank = H5Pget_chunk(dcpl.get(), 2, chunk);
      const size_t chunk_bytes = shape_bytes({static_cast<size_t>(chunk[0]), rank == 2 ? static_cast<size_t>(chunk[1]) : 0}, H5Tget_size(type.get()));
      if (rank < 1 || (rank == 2 && chunk[1] > s.width()) || chunk_bytes > std::max(claimed, kMaxChunkBytes))
        throw fail(key, "has chunks of " + std::to_string(chunk[0]) + (rank == 2 ? " x " + std::to_string(chunk[1]) : std::string()) +
                            " for extent " + s.text() + " (a damaged or crafted file)");
    }
    const bool fits = filtered ? claimed / kMaxInflateRatio <= stored + kInflateSlack : claimed <= stored;
    if (!fits && claimed > 0)
      throw fail(key, "has extent " + s.text() + ", " + (claimed == SIZE_MAX ? std::string("more bytes than fit in memory") : std::to_string(claimed) + " bytes") +
                          ", but stores " + std::to_string(stored) + (filtered ? " bytes compressed" : " bytes"));
  }

  void read(const Handle& d, hid_t memory_type, void* out, const std::string& key) const {
    if (H5Dread(d.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0) throw fail(key, "cannot be read (damaged file or unconvertible type)");
  }

  std::string path_;
  Handle file_;
};

class Hdf5Sink final : public ArraySink {
 public:
  explicit Hdf5Sink(std::string path) : path_(std::move(path)), tmp_(path_ + ".tmp") {
    silence_hdf5();
    Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
    H5Pset_obj_track_times(fcpl.get(), false);  // no clock in the file: same data, same bytes
    file_ = H5Fcreate(tmp_.c_str(), H5F_ACC_TRUNC, fcpl.get(), H5P_DEFAULT);
    if (file_ < 0) throw Error(tmp_ + ": cannot create an HDF5 file");
  }
  ~Hdf5Sink() override {
    if (file_ >= 0) H5Fclose(file_);
    if (!committed_) std::filesystem::remove(tmp_);
  }

  void add_floats(const std::string& key, const float* data, Shape shape) override {
    write(key, H5T_IEEE_F32LE, data, shape, sizeof(float));
  }
  void add_flags(const std::string& key, const uint8_t* data, Shape shape) override {
    Handle type(H5Tenum_create(H5T_NATIVE_INT8), H5Tclose);
    for (int8_t value : {0, 1}) H5Tenum_insert(type.get(), value ? "TRUE" : "FALSE", &value);
    write(key, type.get(), data, shape, 1);
  }
  void add_integers(const std::string& key, const uint64_t* data, Shape shape) override {
    write(key, H5T_STD_U64LE, data, shape, sizeof(uint64_t));
  }
  void add_text(const std::string& key, const std::string& text) override {
    Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(type.get(), H5T_VARIABLE);
    H5Tset_cset(type.get(), H5T_CSET_UTF8);
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle a(H5Acreate2(file_, key.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    const char* value = text.c_str();
    if (!a.ok() || H5Awrite(a.get(), type.get(), &value) < 0) throw Error(tmp_ + ": cannot write attribute '" + key + "'");
  }
  void commit() override {
    const bool closed = H5Fclose(file_) >= 0;
    file_ = -1;
    if (!closed) throw Error(tmp_ + ": cannot complete the HDF5 file");
    std::filesystem::rename(tmp_, path_);
    committed_ = true;
  }

 private:
  // Chunks of about 256 KiB, compressed here on every core exactly as HDF5's deflate filter
  // would (zlib's compress2 at the same level, edge chunks zero-padded: the same bytes), then
  // written in order as raw chunks.
  void write(const std::string& key, hid_t file_type, const void* data, Shape shape, size_t item_size) {
    if (shape.rows == 0) throw Error(tmp_ + ": key '" + key + "': no rows to write");
    const int rank = shape.cols == 0 ? 1 : 2;
    const size_t row_bytes = shape.width() * item_size;
    const hsize_t dims[2] = {shape.rows, shape.width()};
    const hsize_t chunk[2] = {std::min<hsize_t>(shape.rows, std::max<size_t>(1, kChunkBytes / row_bytes)), shape.width()};
    Handle space(H5Screate_simple(rank, dims, nullptr), H5Sclose);
    Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    H5Pset_chunk(dcpl.get(), rank, chunk);
    H5Pset_deflate(dcpl.get(), kGzipLevel);
    H5Pset_obj_track_times(dcpl.get(), false);
    Handle d(H5Dcreate2(file_, key.c_str(), file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), H5Dclose);
    if (!d.ok()) throw Error(tmp_ + ": cannot create key '" + key + "'");
    const size_t chunk_rows = chunk[0], chunk_bytes = chunk_rows * row_bytes, chunks = (shape.rows + chunk_rows - 1) / chunk_rows;
    std::vector<std::vector<Bytef>> packed(std::min(chunks, kChunksPerBatch));
    for (size_t first = 0; first < chunks; first += kChunksPerBatch) {
      const size_t count = std::min(kChunksPerBatch, chunks - first);
      parallel_for(count, [&](size_t j) {
        const size_t c = first + j, rows = std::min(chunk_rows, shape.rows - c * chunk_rows);
        const Bytef* source = static_cast<const Bytef*>(data) + c * chunk_bytes;
        std::vector<Bytef> padded;
        if (rows < chunk_rows) {  // the edge chunk, padded with HDF5's fill value 0
          padded.assign(chunk_bytes, 0);
          std::memcpy(padded.data(), source, rows * row_bytes);
          source = padded.data();
        }
        uLongf length = compressBound(chunk_bytes);
        packed[j].resize(length);
        if (compress2(packed[j].data(), &length, source, chunk_bytes, kGzipLevel) != Z_OK) packed[j].clear();
        else packed[j].resize(length);
      });
      for (size_t j = 0; j < count; ++j) {
        const hsize_t offset[2] = {(first + j) * chunk_rows, 0};
        if (packed[j].empty() || H5Dwrite_chunk(d.get(), H5P_DEFAULT, 0, offset, packed[j].size(), packed[j].data()) < 0)
          throw Error(tmp_ + ": cannot write key '" + key + "'");
      }
    }
  }

  std::string path_, tmp_;
  hid_t file_ = -1;
  bool committed_ = false;
};

}  // namespace

std::unique_ptr<ArraySource> open_hdf5(const std::string& path) { return std::make_unique<Hdf5Source>(path); }
std::unique_ptr<ArraySink> create_hdf5(const std::string& path) { return std::make_unique<Hdf5Sink>(path); }

}  // namespace poce::interop
