#pragma once
// Named arrays in the containers other toolkits use (an HDF5 file, an npz archive), behind
// one interface, so that each exchange format is only a list of names and shapes.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace poce::interop {

// rows x cols, row-major; cols == 0 marks a 1-D array of `rows` values.
struct Shape {
  size_t rows = 0, cols = 0;
  size_t width() const { return cols == 0 ? 1 : cols; }
  std::string text() const {  // as numpy prints it
    std::string out = "(";
    out += std::to_string(rows);
    out += cols == 0 ? "," : ", " + std::to_string(cols);
    return out + ")";
  }
};

// The bytes `shape` of `item_size`-byte elements takes; SIZE_MAX when that overflows.
inline size_t shape_bytes(Shape shape, size_t item_size) {
  size_t elements = 0, bytes = 0;
  if (__builtin_mul_overflow(shape.rows, shape.width(), &elements) || __builtin_mul_overflow(elements, item_size, &bytes)) return SIZE_MAX;
  return bytes;
}

// Deflate inflates at most about 1032:1: a member or dataset claiming more than that over
// its stored bytes is refused before anything is allocated for it.
inline constexpr size_t kMaxInflateRatio = 1032;
inline constexpr size_t kInflateSlack = 1 << 16;

// Reading: every error names the file and the key.
class ArraySource {
 public:
  virtual ~ArraySource() = default;
  virtual const std::string& path() const = 0;
  virtual bool has(const std::string& key) const = 0;
  // Throws when the key is missing or is not 1-D or 2-D.
  virtual Shape shape(const std::string& key) const = 0;
  // Float32 or float64 data as float32; any other type is an error.
  virtual std::vector<float> floats(const std::string& key) const = 0;
  // Booleans, integers or floats, each 0 or 1.
  virtual std::vector<uint8_t> flags(const std::string& key) const = 0;
  // Unsigned or non-negative signed integers.
  virtual std::vector<uint64_t> integers(const std::string& key) const = 0;
  // A text entry written by ArraySink::add_text, or "" when there is none.
  virtual std::string text(const std::string& key) const = 0;
};

// Writing into PATH.tmp; commit() renames it to PATH, and a sink destroyed uncommitted
// removes the temporary file. The data passed in must stay valid until commit() (the npz
// sink reads it then, to avoid a copy).
class ArraySink {
 public:
  virtual ~ArraySink() = default;
  virtual void add_floats(const std::string& key, const float* data, Shape shape) = 0;
  virtual void add_flags(const std::string& key, const uint8_t* data, Shape shape) = 0;
  virtual void add_integers(const std::string& key, const uint64_t* data, Shape shape) = 0;
  virtual void add_text(const std::string& key, const std::string& text) = 0;
  virtual void commit() = 0;
};

// HDF5 (DSRL/D4RL): float32 datasets with gzip, booleans as h5py's enum, text as a root
// attribute.
std::unique_ptr<ArraySource> open_hdf5(const std::string& path);
std::unique_ptr<ArraySink> create_hdf5(const std::string& path);

// npz (numpy's zip of .npy members): float32 '<f4', booleans '|b1', uint64 '<u8', text as a
// uint8 array; members stored uncompressed as np.savez does. `mtime` stamps the members.
std::unique_ptr<ArraySource> open_npz(const std::string& path);
std::unique_ptr<ArraySink> create_npz(const std::string& path, int64_t mtime);

}  // namespace poce::interop
