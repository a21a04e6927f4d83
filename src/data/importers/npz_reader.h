#pragma once
// Streaming reader for .npz archives (zip of .npy members, stored or deflated) through libzip.
// Each member's .npy header is parsed with npy::parse_header (dtype, fortran_order, shape) and
// rows are read sequentially, so a 7 GB member never has to fit in memory.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/npy.h"

struct zip;
struct zip_file;

namespace ne::data::import {

class NpzMember {
 public:
  NpzMember(zip_file* f, std::string what, std::uint64_t size);
  ~NpzMember();
  NpzMember(const NpzMember&) = delete;
  NpzMember& operator=(const NpzMember&) = delete;
  const npy::Header& header() const { return header_; }
  std::int64_t rows() const { return header_.shape.empty() ? 1 : header_.shape[0]; }
  std::size_t row_bytes() const { return row_bytes_; }
  // Reads the next n rows into dst (n * row_bytes() bytes); DataError on a short read.
  void read_rows(void* dst, std::int64_t n);
  const std::string& what() const { return what_; }

 private:
  void init(std::uint64_t size);
  void read_exact(void* dst, std::size_t bytes);
  zip_file* f_;
  std::string what_;
  npy::Header header_;
  std::size_t row_bytes_ = 0;
  std::int64_t rows_read_ = 0;
};

class NpzReader {
 public:
  explicit NpzReader(const std::filesystem::path& path);
  ~NpzReader();
  NpzReader(const NpzReader&) = delete;
  NpzReader& operator=(const NpzReader&) = delete;
  std::vector<std::string> keys() const;  // member names without ".npy"
  bool has(const std::string& key) const;
  // Opens member `key` (file "key.npy"); checks the compression method and that the member's
  // size matches its header's shape.
  std::unique_ptr<NpzMember> open(const std::string& key) const;

 private:
  std::string path_;
  std::uint64_t archive_bytes_ = 0;
  zip* za_ = nullptr;
};

}  // namespace ne::data::import
