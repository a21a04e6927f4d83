#include "data/importers/npz_reader.h"

#include <zip.h>

#include <cstring>

#include "common/error.h"
#include "common/zip_bounds.h"

namespace ne::data::import {

NpzMember::NpzMember(zip_file* f, std::string what, std::uint64_t size) : f_(f), what_(std::move(what)) {
  try {
    init(size);
  } catch (...) {
    zip_fclose(f_);
    throw;
  }
}

void NpzMember::init(std::uint64_t size) {
  // Header: magic(6) version(2) length(2 or 4) dict; read the fixed part, then the dict.
  std::vector<std::uint8_t> buf(12);
  read_exact(buf.data(), 10);
  std::size_t pre = 10, hlen = buf[8] | (buf[9] << 8);
  if (std::memcmp(buf.data(), "\x93NUMPY", 6) == 0 && (buf[6] == 2 || buf[6] == 3)) {
    read_exact(buf.data() + 10, 2);
    pre = 12;
    hlen = buf[8] | (buf[9] << 8) | (buf[10] << 16) | (static_cast<std::size_t>(buf[11]) << 24);
  }
  NE_CHECK(hlen < (1u << 20), DataError, "{}: .npy header length {} is absurd", what_, hlen);
  NE_CHECK(std::memcmp(buf.data(), "\x93NUMPY", 6) == 0, DataError, "{}: not a .npy member (bad magic)", what_);
  buf.resize(pre + hlen);
  read_exact(buf.data() + pre, hlen);
  header_ = npy::parse_header(buf.data(), buf.size(), what_);  // rejects fortran_order, big-endian, unknown dtypes
  row_bytes_ = npy::dtype_size(header_.dtype);
  for (std::size_t k = 1; k < header_.shape.size(); ++k) row_bytes_ *= static_cast<std::size_t>(header_.shape[k]);
  const std::uint64_t want = header_.data_offset + static_cast<std::uint64_t>(rows()) * row_bytes_;
  NE_CHECK(want == size, DataError, "{}: shape {} needs {} bytes but the member holds {} (truncated or corrupt)", what_,
           header_.shape_str(), want, size);
}

NpzMember::~NpzMember() {
  if (f_) zip_fclose(f_);
}

void NpzMember::read_exact(void* dst, std::size_t bytes) {
  auto* p = static_cast<std::uint8_t*>(dst);
  while (bytes > 0) {
    zip_int64_t n = zip_fread(f_, p, bytes);
    NE_CHECK(n > 0, DataError, "{}: read failed or member truncated ({})", what_, n < 0 ? zip_file_strerror(f_) : "end of data");
    p += n;
    bytes -= static_cast<std::size_t>(n);
  }
}

void NpzMember::read_rows(void* dst, std::int64_t n) {
  NE_CHECK(n >= 0 && rows_read_ + n <= rows(), DataError, "{}: reading rows {}..{} of {}", what_, rows_read_,
           rows_read_ + n, rows());
  read_exact(dst, static_cast<std::size_t>(n) * row_bytes_);
  rows_read_ += n;
}

NpzReader::NpzReader(const std::filesystem::path& path) : path_(path.string()) {
  std::error_code ec;
  archive_bytes_ = std::filesystem::file_size(path, ec);
  NE_CHECK(!ec, DataError, "{}: cannot open: {}", path_, ec.message());
  int err = 0;
  za_ = zip_open(path_.c_str(), ZIP_RDONLY, &err);
  if (!za_) {
    zip_error_t ze;
    zip_error_init_with_code(&ze, err);
    std::string msg = zip_error_strerror(&ze);
    zip_error_fini(&ze);
    throw DataError(path_ + ": cannot open as a zip/npz archive: " + msg);
  }
}

NpzReader::~NpzReader() {
  if (za_) zip_discard(za_);
}

std::vector<std::string> NpzReader::keys() const {
  std::vector<std::string> k;
  zip_int64_t n = zip_get_num_entries(za_, 0);
  for (zip_int64_t i = 0; i < n; ++i) {
    const char* raw = zip_get_name(za_, static_cast<zip_uint64_t>(i), 0);
    NE_CHECK(raw, DataError, "{}: cannot read the name of zip entry {}: {}", path_, i, zip_strerror(za_));
    std::string name = raw;
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) name.resize(name.size() - 4);
    k.push_back(name);
  }
  return k;
}

bool NpzReader::has(const std::string& key) const { return zip_name_locate(za_, (key + ".npy").c_str(), 0) >= 0; }

std::unique_ptr<NpzMember> NpzReader::open(const std::string& key) const {
  const std::string member = key + ".npy";
  const std::string what = path_ + ":" + member;
  zip_int64_t idx = zip_name_locate(za_, member.c_str(), 0);
  if (idx < 0) {
    std::string ks;
    for (auto& k : keys()) ks += (ks.empty() ? "" : ", ") + k;
    throw DataError(fmt::format("{}: no member '{}' (members: {})", path_, member, ks));
  }
  zip_stat_t st;
  zip_stat_init(&st);
  NE_CHECK(zip_stat_index(za_, static_cast<zip_uint64_t>(idx), 0, &st) == 0, DataError, "{}: cannot stat", what);
  NE_CHECK(st.comp_method == ZIP_CM_STORE || st.comp_method == ZIP_CM_DEFLATE, DataError,
           "{}: compression method {} is not supported (stored or deflated only)", what, st.comp_method);
  NE_CHECK((st.valid & ZIP_STAT_SIZE) && (st.valid & ZIP_STAT_COMP_SIZE), DataError, "{}: member sizes unknown",
           what);
  const auto problem = zip_member_size_problem(st.comp_method == ZIP_CM_STORE, st.comp_size, st.size, archive_bytes_);
  NE_CHECK(problem.empty(), DataError, "{}: {}", what, problem);
  zip_file* f = zip_fopen_index(za_, static_cast<zip_uint64_t>(idx), 0);
  NE_CHECK(f, DataError, "{}: cannot open member: {}", what, zip_strerror(za_));
  return std::make_unique<NpzMember>(f, what, st.size);
}

}  // namespace ne::data::import
