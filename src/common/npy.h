#pragma once
// NumPy .npy files (format versions 1.0-3.0): header parsing/writing, small-array load/save, a
// streaming writer for arrays larger than RAM, and a read-only memory map for random row access.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/fs.h"

namespace ne::npy {

enum class DType { f32, f64, i64, i32, u8, b1 };
std::size_t dtype_size(DType d);
const char* dtype_descr(DType d);  // little-endian descr, e.g. "<f4"
const char* dtype_name(DType d);   // "float32", ...

template <class T> DType dtype_of();
template <> inline DType dtype_of<float>() { return DType::f32; }
template <> inline DType dtype_of<double>() { return DType::f64; }
template <> inline DType dtype_of<std::int64_t>() { return DType::i64; }
template <> inline DType dtype_of<std::int32_t>() { return DType::i32; }
template <> inline DType dtype_of<std::uint8_t>() { return DType::u8; }

struct Header {
  DType dtype = DType::f32;
  bool fortran_order = false;
  std::vector<std::int64_t> shape;
  std::size_t data_offset = 0;  // bytes before the array data
  std::int64_t numel() const;
  std::string shape_str() const;  // "(N, C, T)"
};

// Parses a header from the first bytes of a file; `what` names the file in error messages.
// Rejects a bad magic, unknown version, unsupported dtype, big-endian data and fortran_order.
Header parse_header(const std::uint8_t* bytes, std::size_t available, const std::string& what);
// Serialises a header (version 1.0, padded so the data starts on a 64-byte boundary, and to at
// least min_bytes in total so that a header can be rewritten in place with a larger row count).
std::string make_header(DType dtype, const std::vector<std::int64_t>& shape, std::size_t min_bytes = 0);

// Reads a whole (small) array, checking its dtype. Throws DataError naming the file.
template <class T>
std::vector<T> load(const std::filesystem::path& path, std::vector<std::int64_t>* shape = nullptr);
// Writes a whole array atomically.
template <class T>
void save(const std::filesystem::path& path, const std::vector<std::int64_t>& shape, const T* data);
template <class T>
void save(const std::filesystem::path& path, const std::vector<T>& v) {
  save(path, {static_cast<std::int64_t>(v.size())}, v.data());
}

// Streams rows of an array. With shape[0] >= 0, commit() checks that exactly that many rows were
// written; with shape[0] == -1 the row count is open and the header is patched at commit().
// commit() renames the file into place; without it the temporary file is removed.
class StreamWriter {
 public:
  static constexpr std::int64_t kOpenRows = -1;
  StreamWriter(const std::filesystem::path& path, DType dtype, std::vector<std::int64_t> shape);
  void write_rows(const void* data, std::int64_t rows);
  std::int64_t rows_written() const { return rows_; }
  std::size_t row_bytes() const { return row_bytes_; }
  void commit();

 private:
  fs::AtomicFile file_;
  DType dtype_;
  std::vector<std::int64_t> shape_;
  std::size_t header_bytes_ = 0;
  std::size_t row_bytes_ = 0;
  std::int64_t rows_ = 0;
};

// A read-only memory map of an .npy file. Rows (along axis 0) are read directly from the page
// cache; release_rows() drops their pages from this process so iterating a 7 GB split keeps the
// resident set at the size of the batches in flight.
class MappedArray {
 public:
  explicit MappedArray(const std::filesystem::path& path);
  ~MappedArray();
  MappedArray(const MappedArray&) = delete;
  MappedArray& operator=(const MappedArray&) = delete;

  const Header& header() const { return header_; }
  const std::vector<std::int64_t>& shape() const { return header_.shape; }
  std::int64_t rows() const { return header_.shape.empty() ? 1 : header_.shape[0]; }
  std::size_t row_bytes() const { return row_bytes_; }
  const std::filesystem::path& path() const { return path_; }
  const std::uint8_t* row_ptr(std::int64_t i) const;
  template <class T> const T* row(std::int64_t i) const { return reinterpret_cast<const T*>(row_ptr(i)); }
  void expect_dtype(DType d) const;  // throws DataError naming the file
  void release_rows(std::int64_t begin, std::int64_t end) const;

 private:
  std::filesystem::path path_;
  Header header_;
  std::uint8_t* base_ = nullptr;
  std::size_t map_bytes_ = 0;
  std::size_t row_bytes_ = 0;
};

}  // namespace ne::npy
