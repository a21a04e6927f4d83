#include "common/npy.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cerrno>
#include <cstring>
#include <fstream>

#include "common/error.h"

namespace ne::npy {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
// Sane maxima for what a header declares, checked before any size arithmetic: numpy's own
// limit of 64 dimensions, and at most 2^50 bytes (1 PiB) of array data.
constexpr std::size_t kMaxDims = 64;
constexpr std::int64_t kMaxDim = std::int64_t{1} << 50;
constexpr std::uint64_t kMaxDataBytes = std::uint64_t{1} << 50;

struct DTypeInfo {
  DType d;
  const char* descr;
  const char* name;
  std::size_t size;
};
constexpr DTypeInfo kTypes[] = {
    {DType::f32, "<f4", "float32", 4}, {DType::f64, "<f8", "float64", 8}, {DType::i64, "<i8", "int64", 8},
    {DType::i32, "<i4", "int32", 4},   {DType::u8, "|u1", "uint8", 1},    {DType::b1, "|b1", "bool", 1},
};

const DTypeInfo& info(DType d) {
  for (const auto& t : kTypes)
    if (t.d == d) return t;
  throw Error("unknown dtype");
}

// Minimal parser for the header dict: {'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }
struct DictParser {
  const std::string& s;
  const std::string& what;
  std::size_t i = 0;
  void ws() {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
  }
  [[noreturn]] void fail(const std::string& msg) const {
    throw DataError(fmt::format("{}: malformed .npy header ({}): {}", what, msg, s));
  }
  void expect(char c) {
    ws();
    if (i >= s.size() || s[i] != c) fail(fmt::format("expected '{}'", c));
    ++i;
  }
  std::string str() {
    ws();
    if (i >= s.size() || (s[i] != '\'' && s[i] != '"')) fail("expected a string");
    char q = s[i++];
    auto e = s.find(q, i);
    if (e == std::string::npos) fail("unterminated string");
    std::string r = s.substr(i, e - i);
    i = e + 1;
    return r;
  }
  bool boolean() {
    ws();
    if (s.compare(i, 4, "True") == 0) { i += 4; return true; }
    if (s.compare(i, 5, "False") == 0) { i += 5; return false; }
    fail("expected True or False");
  }
  std::vector<std::int64_t> tuple() {
    expect('(');
    std::vector<std::int64_t> v;
    for (;;) {
      ws();
      if (i < s.size() && s[i] == ')') { ++i; break; }
      std::size_t start = i;
      while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
      if (start == i) fail("expected a dimension");
      std::int64_t d = 0;
      auto [end, ec] = std::from_chars(s.data() + start, s.data() + i, d);
      if (ec != std::errc() || end != s.data() + i || d > kMaxDim) fail("dimension out of range");
      if (v.size() >= kMaxDims) fail(fmt::format("more than {} dimensions", kMaxDims));
      v.push_back(d);
      ws();
      if (i < s.size() && s[i] == ',') ++i;
    }
    return v;
  }
};

}  // namespace

std::size_t dtype_size(DType d) { return info(d).size; }
const char* dtype_descr(DType d) { return info(d).descr; }
const char* dtype_name(DType d) { return info(d).name; }

std::int64_t Header::numel() const {
  std::int64_t n = 1;
  for (auto s : shape) n *= s;
  return n;
}

std::string Header::shape_str() const {
  std::string r = "(";
  for (std::size_t k = 0; k < shape.size(); ++k) r += (k ? ", " : "") + std::to_string(shape[k]);
  return r + ")";
}

Header parse_header(const std::uint8_t* bytes, std::size_t available, const std::string& what) {
  NE_CHECK(available >= 10 && std::memcmp(bytes, kMagic, 6) == 0, DataError,
           "{}: not a .npy file (bad magic)", what);
  int major = bytes[6];
  std::size_t hlen = 0, pre = 0;
  if (major == 1) {
    hlen = bytes[8] | (bytes[9] << 8);
    pre = 10;
  } else if (major == 2 || major == 3) {
    NE_CHECK(available >= 12, DataError, "{}: truncated .npy header", what);
    hlen = bytes[8] | (bytes[9] << 8) | (bytes[10] << 16) | (static_cast<std::size_t>(bytes[11]) << 24);
    pre = 12;
  } else {
    throw DataError(fmt::format("{}: unsupported .npy format version {}", what, major));
  }
  NE_CHECK(pre + hlen <= available, DataError, "{}: truncated .npy header", what);
  std::string dict(reinterpret_cast<const char*>(bytes + pre), hlen);
  DictParser p{dict, what};
  Header h;
  bool have_descr = false, have_order = false, have_shape = false;
  std::string descr;
  p.expect('{');
  for (;;) {
    p.ws();
    if (p.i < dict.size() && dict[p.i] == '}') break;
    std::string key = p.str();
    p.expect(':');
    if (key == "descr") { descr = p.str(); have_descr = true; }
    else if (key == "fortran_order") { h.fortran_order = p.boolean(); have_order = true; }
    else if (key == "shape") { h.shape = p.tuple(); have_shape = true; }
    else p.fail("unknown key '" + key + "'");
    p.ws();
    if (p.i < dict.size() && dict[p.i] == ',') ++p.i;
  }
  NE_CHECK(have_descr && have_order && have_shape, DataError,
           "{}: .npy header lacks descr, fortran_order or shape", what);
  bool found = false;
  for (const auto& t : kTypes) {
    std::string alt = t.descr;
    if (descr == t.descr || (alt[0] == '<' && descr == "=" + alt.substr(1)) ||
        (alt[0] == '|' && descr == "<" + alt.substr(1))) {
      h.dtype = t.d;
      found = true;
    }
  }
  NE_CHECK(found, DataError, "{}: unsupported dtype '{}' (need little-endian float32/64, int32/64, uint8, bool)",
           what, descr);
  NE_CHECK(!h.fortran_order, DataError, "{}: fortran_order arrays are not supported (save C-order)", what);
  for (auto d : h.shape) NE_CHECK(d >= 0, DataError, "{}: negative dimension", what);
  // numel(), row sizes and every byte count derived from the shape stay far from overflow from
  // here on: the product of the dimensions (a 0 counted as 1) times the item size is bounded.
  std::uint64_t data_bytes = info(h.dtype).size;
  for (auto d : h.shape)
    NE_CHECK(!__builtin_mul_overflow(data_bytes, static_cast<std::uint64_t>(std::max<std::int64_t>(d, 1)), &data_bytes) &&
                 data_bytes <= kMaxDataBytes,
             DataError, "{}: shape {} is absurdly large (more than 2^50 bytes)", what, h.shape_str());
  // an array with no elements but 2^24+ rows or columns holds nothing yet costs a reader a loop of
  // that length (found by fuzz_npy: shape (65555555555, 0))
  if (std::find(h.shape.begin(), h.shape.end(), 0) != h.shape.end())
    for (auto d : h.shape)
      NE_CHECK(d <= (std::int64_t{1} << 24), DataError, "{}: shape {} is empty but has a dimension of {} (> 2^24)",
               what, h.shape_str(), d);
  h.data_offset = pre + hlen;
  return h;
}

std::string make_header(DType dtype, const std::vector<std::int64_t>& shape, std::size_t min_bytes) {
  // numpy's repr of the shape tuple: "()", "(3,)", "(3, 4)"
  std::string sh = "(";
  for (std::size_t k = 0; k < shape.size(); ++k) sh += (k ? ", " : "") + std::to_string(shape[k]);
  sh += shape.size() == 1 ? ",)" : ")";
  std::string dict = fmt::format("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}", dtype_descr(dtype), sh);
  std::size_t total = 10 + dict.size() + 1;
  std::size_t pad = (64 - total % 64) % 64;
  while (total + pad < min_bytes) pad += 64;
  dict += std::string(pad, ' ') + "\n";
  NE_CHECK(dict.size() < 65536, Error, "npy header too long");
  std::string out(kMagic, 6);
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(dict.size() & 0xff);
  out += static_cast<char>((dict.size() >> 8) & 0xff);
  return out + dict;
}

template <class T>
std::vector<T> load(const std::filesystem::path& path, std::vector<std::int64_t>* shape) {
  MappedArray m(path);
  m.expect_dtype(dtype_of<T>());
  if (shape) *shape = m.shape();
  std::vector<T> v(static_cast<std::size_t>(m.header().numel()));
  if (!v.empty()) std::memcpy(v.data(), m.row_ptr(0) , v.size() * sizeof(T));
  return v;
}

template <class T>
void save(const std::filesystem::path& path, const std::vector<std::int64_t>& shape, const T* data) {
  fs::AtomicFile f(path);
  f.write(make_header(dtype_of<T>(), shape));
  std::int64_t n = 1;
  for (auto s : shape) n *= s;
  f.write(data, static_cast<std::size_t>(n) * sizeof(T));
  f.commit();
}

#define NE_NPY_INSTANTIATE(T)                                                                 \
  template std::vector<T> load<T>(const std::filesystem::path&, std::vector<std::int64_t>*); \
  template void save<T>(const std::filesystem::path&, const std::vector<std::int64_t>&, const T*);
NE_NPY_INSTANTIATE(float)
NE_NPY_INSTANTIATE(double)
NE_NPY_INSTANTIATE(std::int64_t)
NE_NPY_INSTANTIATE(std::int32_t)
NE_NPY_INSTANTIATE(std::uint8_t)
#undef NE_NPY_INSTANTIATE

StreamWriter::StreamWriter(const std::filesystem::path& path, DType dtype, std::vector<std::int64_t> shape)
    : file_(path), dtype_(dtype), shape_(std::move(shape)) {
  NE_CHECK(!shape_.empty(), Error, "{}: stream writer needs at least one dimension", path.string());
  row_bytes_ = dtype_size(dtype);
  for (std::size_t k = 1; k < shape_.size(); ++k) row_bytes_ *= static_cast<std::size_t>(shape_[k]);
  auto probe = shape_;
  if (probe[0] == kOpenRows) probe[0] = 999999999999LL;  // room for any row count
  std::string h = make_header(dtype, probe);
  header_bytes_ = h.size();
  if (shape_[0] == kOpenRows) {  // placeholder with 0 rows, patched at commit
    probe[0] = 0;
    h = make_header(dtype, probe, header_bytes_);
  }
  file_.write(h);
}

void StreamWriter::write_rows(const void* data, std::int64_t rows) {
  NE_CHECK(shape_[0] == kOpenRows || rows_ + rows <= shape_[0], Error, "{}: more rows written than the declared {}",
           file_.path().string(), shape_[0]);
  file_.write(data, row_bytes_ * static_cast<std::size_t>(rows));
  rows_ += rows;
}

void StreamWriter::commit() {
  if (shape_[0] == kOpenRows) {
    auto final_shape = shape_;
    final_shape[0] = rows_;
    std::string h = make_header(dtype_, final_shape, header_bytes_);
    NE_CHECK(h.size() == header_bytes_, Error, "{}: header size changed", file_.path().string());
    file_.seek(0);
    file_.write(h);
    shape_[0] = rows_;
  }
  NE_CHECK(rows_ == shape_[0], Error, "{}: {} rows written, {} declared", file_.path().string(), rows_,
           shape_[0]);
  file_.commit();
}

MappedArray::MappedArray(const std::filesystem::path& path) : path_(path) {
  int fd = ::open(path.c_str(), O_RDONLY);
  NE_CHECK(fd >= 0, DataError, "cannot open {}: {}", path.string(), std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    throw DataError(fmt::format("cannot stat {}", path.string()));
  }
  map_bytes_ = static_cast<std::size_t>(st.st_size);
  if (map_bytes_ < 10) {
    ::close(fd);
    throw DataError(fmt::format("{}: not a .npy file (only {} bytes)", path.string(), map_bytes_));
  }
  void* p = ::mmap(nullptr, map_bytes_, PROT_READ, MAP_SHARED, fd, 0);
  ::close(fd);
  NE_CHECK(p != MAP_FAILED, DataError, "cannot mmap {}: {}", path.string(), std::strerror(errno));
  base_ = static_cast<std::uint8_t*>(p);
  try {
    header_ = parse_header(base_, map_bytes_, path.string());
    std::size_t es = dtype_size(header_.dtype);
    row_bytes_ = es;
    for (std::size_t k = 1; k < header_.shape.size(); ++k) row_bytes_ *= static_cast<std::size_t>(header_.shape[k]);
    std::size_t need = header_.data_offset + static_cast<std::size_t>(header_.numel()) * es;
    NE_CHECK(map_bytes_ >= need, DataError, "{}: truncated: header says shape {} ({} bytes) but the file has {}",
             path.string(), header_.shape_str(), need, map_bytes_);
    NE_CHECK(map_bytes_ == need, DataError, "{}: {} trailing bytes after the array of shape {}", path.string(),
             map_bytes_ - need, header_.shape_str());
  } catch (...) {
    ::munmap(base_, map_bytes_);
    throw;
  }
  ::madvise(base_, map_bytes_, MADV_RANDOM);
}

MappedArray::~MappedArray() {
  if (base_) ::munmap(base_, map_bytes_);
}

const std::uint8_t* MappedArray::row_ptr(std::int64_t i) const {
  return base_ + header_.data_offset + static_cast<std::size_t>(i) * row_bytes_;
}

void MappedArray::expect_dtype(DType d) const {
  NE_CHECK(header_.dtype == d, DataError, "{}: dtype is {}, expected {}", path_.string(), dtype_name(header_.dtype),
           dtype_name(d));
}

void MappedArray::release_rows(std::int64_t begin, std::int64_t end) const {
  static const std::size_t page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
  std::size_t lo = header_.data_offset + static_cast<std::size_t>(begin) * row_bytes_;
  std::size_t hi = header_.data_offset + static_cast<std::size_t>(end) * row_bytes_;
  lo = lo / page * page;
  hi = std::min(map_bytes_, (hi + page - 1) / page * page);
  if (hi > lo) ::madvise(base_ + lo, hi - lo, MADV_DONTNEED);
}

}  // namespace ne::npy
