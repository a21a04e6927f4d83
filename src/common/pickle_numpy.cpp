#include "common/pickle_numpy.h"

#include <cstdlib>
#include <cstring>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace ne::pickle {
namespace {

bool named(const Value& v, std::string_view module_tail, std::string_view name) {
  // numpy < 2 pickles numpy.core.*, numpy 2 numpy._core.*
  if (v.kind != Value::object) return false;
  for (const char* root : {"numpy.core.", "numpy._core."})
    if (v.s == std::string(root) + std::string(module_tail) + "." + std::string(name)) return true;
  return false;
}

[[noreturn]] void raise(Fail fail, const std::string& msg) {
  fail(msg);
  std::abort();
}

struct DType {
  char kind;
  int size;
};

DType parse_dtype(const Value& v, const std::string& what, Fail fail) {
  if (v.kind != Value::object || v.s != "numpy.dtype" || v.items.empty() || v.items[0]->kind != Value::str)
    raise(fail, fmt::format("{}: the array's dtype is not a numpy dtype", what));
  const std::string& code = v.items[0]->s;  // 'f4', 'i8', 'u1', 'b1', 'f2', ...
  const bool known = code.size() == 2 && std::string_view("fiub").find(code[0]) != std::string_view::npos &&
                     std::string_view("1248").find(code[1]) != std::string_view::npos;
  if (!known || (code[0] == 'f' && code[1] == '1') || (code[0] == 'b' && code[1] != '1'))
    raise(fail, fmt::format("{}: unsupported array dtype '{}' (numbers and booleans only)", what, code));
  const DType t{code[0], code[1] - '0'};
  // state (3, byte order, ...): '<' little, '|' not applicable, '=' native (little here), '>' big
  if (v.state && v.state->kind == Value::tuple && v.state->items.size() > 1 && v.state->items[1]->kind == Value::str) {
    const std::string& order = v.state->items[1]->s;
    if (order == ">" && t.size > 1) raise(fail, fmt::format("{}: big-endian arrays are not supported", what));
  }
  return t;
}

std::vector<std::int64_t> parse_shape(const Value& v, const std::string& what, Fail fail) {
  if (v.kind != Value::tuple || v.items.size() > 32) raise(fail, fmt::format("{}: the array's shape is not a tuple", what));
  std::vector<std::int64_t> shape;
  for (const auto* d : v.items) {
    if (d->kind != Value::integer || d->i < 0 || d->i > (std::int64_t{1} << 40))
      raise(fail, fmt::format("{}: the array's shape holds something that is not a size", what));
    shape.push_back(d->i);
  }
  return shape;
}

std::string_view raw_bytes(const Value& v, const std::string& what, Fail fail) {
  if (v.kind == Value::bytes) return v.b;
  if (v.kind == Value::str) return v.s;  // Python 2's str
  raise(fail, fmt::format("{}: the array's data is a {}, not bytes (object arrays are not supported)", what,
                          v.kind_name()));
}

void check_size(const NdArray& a, const std::string& what, Fail fail) {
  __int128 n = a.item_size;
  for (auto d : a.shape) {
    n *= d;
    if (n > (__int128{1} << 62)) n = __int128{1} << 62;
  }
  if (n != static_cast<__int128>(a.data.size()))
    raise(fail, fmt::format("{}: the array declares shape {} of {} ({} bytes) but holds {} bytes", what, a.shape_str(),
                            a.dtype_str(), static_cast<long long>(n), a.data.size()));
}

float half_to_float(std::uint16_t h) {
  const std::uint32_t sign = (h & 0x8000u) << 16, exp = (h >> 10) & 0x1f, mant = h & 0x3ff;
  std::uint32_t f;
  if (exp == 0) {
    if (mant == 0) {
      f = sign;
    } else {  // subnormal: normalise
      int e = -1;
      std::uint32_t m = mant;
      do {
        ++e;
        m <<= 1;
      } while ((m & 0x400) == 0);
      f = sign | ((127 - 15 - e) << 23) | ((m & 0x3ff) << 13);
    }
  } else if (exp == 31) {
    f = sign | 0x7f800000u | (mant << 13);
  } else {
    f = sign | ((exp + 127 - 15) << 23) | (mant << 13);
  }
  float out;
  std::memcpy(&out, &f, 4);
  return out;
}

template <class T>
T load(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

}  // namespace

std::int64_t NdArray::numel() const {
  std::int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

std::string NdArray::dtype_str() const {
  const char* base = kind == 'f' ? "float" : kind == 'i' ? "int" : kind == 'u' ? "uint" : "bool";
  return kind == 'b' ? std::string(base) : fmt::format("{}{}", base, 8 * item_size);
}

std::string NdArray::shape_str() const { return fmt::format("({})", fmt::join(shape, ", ")); }

bool is_ndarray(const Value& v) {
  return named(v, "multiarray", "_reconstruct") || named(v, "numeric", "_frombuffer");
}

NdArray as_ndarray(const Value& v, const std::string& what, Fail fail) {
  NdArray a;
  if (named(v, "numeric", "_frombuffer")) {  // (buffer, dtype, shape, order)
    if (v.items.size() != 4) raise(fail, fmt::format("{}: bad numpy _frombuffer arguments", what));
    const DType t = parse_dtype(*v.items[1], what, fail);
    a.kind = t.kind;
    a.item_size = t.size;
    a.shape = parse_shape(*v.items[2], what, fail);
    a.fortran = v.items[3]->kind == Value::str && v.items[3]->s == "F";
    a.data = raw_bytes(*v.items[0], what, fail);
  } else if (named(v, "multiarray", "_reconstruct")) {  // BUILD state ([version,] shape, dtype, fortran, data)
    const Value* st = v.state;
    if (!st || st->kind != Value::tuple || (st->items.size() != 5 && st->items.size() != 4))
      raise(fail, fmt::format("{}: a numpy array without its state", what));
    const std::size_t o = st->items.size() == 5 ? 1 : 0;
    const DType t = parse_dtype(*st->items[o + 1], what, fail);
    a.kind = t.kind;
    a.item_size = t.size;
    a.shape = parse_shape(*st->items[o], what, fail);
    a.fortran = st->items[o + 2]->kind == Value::boolean && st->items[o + 2]->i != 0;
    a.data = raw_bytes(*st->items[o + 3], what, fail);
  } else {
    raise(fail, fmt::format("{}: expected a numpy array, found a {}{}", what, v.kind_name(),
                            v.kind == Value::object ? " '" + v.s + "'" : std::string()));
  }
  check_size(a, what, fail);
  return a;
}

std::vector<float> to_float32(const NdArray& a, const std::string& what, Fail fail) {
  if (a.kind != 'f') raise(fail, fmt::format("{}: expected a float array, found {}", what, a.dtype_str()));
  if (a.fortran && a.shape.size() > 1) raise(fail, fmt::format("{}: Fortran-ordered arrays are not supported", what));
  std::vector<float> out(static_cast<std::size_t>(a.numel()));
  const char* p = a.data.data();
  for (std::size_t k = 0; k < out.size(); ++k, p += a.item_size)
    out[k] = a.item_size == 4   ? load<float>(p)
             : a.item_size == 8 ? static_cast<float>(load<double>(p))
                                : half_to_float(load<std::uint16_t>(p));
  return out;
}

// A numpy scalar: numpy.core.multiarray.scalar(dtype, bytes) -> the dtype code ('i8', 'f4', ...) and bytes.
static bool numpy_scalar(const Value& v, std::string& code, std::string_view& bytes) {
  if (!named(v, "multiarray", "scalar") || v.items.size() != 2 || v.items[1]->kind != Value::bytes) return false;
  const Value& dt = *v.items[0];
  if (dt.kind != Value::object || dt.items.empty() || dt.items[0]->kind != Value::str) return false;
  code = dt.items[0]->s;
  bytes = v.items[1]->b;
  return true;
}

bool as_int(const Value& v, std::int64_t& out) {
  if (v.kind == Value::integer || v.kind == Value::boolean) {
    out = v.i;
    return true;
  }
  std::string code;
  std::string_view b;
  if (!numpy_scalar(v, code, b)) return false;
  if (code.size() != 2 || (code[0] != 'i' && code[0] != 'u') || b.size() != static_cast<std::size_t>(code[1] - '0'))
    return false;
  std::uint64_t u = 0;
  for (std::size_t k = 0; k < b.size(); ++k) u |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(b[k])) << (8 * k);
  if (code[0] == 'i' && b.size() < 8 && ((u >> (8 * b.size() - 1)) & 1)) u |= ~std::uint64_t{0} << (8 * b.size());
  if (code[0] == 'u' && b.size() == 8 && (u >> 63)) return false;
  std::memcpy(&out, &u, 8);
  return true;
}

bool as_double(const Value& v, double& out) {
  std::int64_t i;
  if (as_int(v, i)) {
    out = static_cast<double>(i);
    return true;
  }
  if (v.kind == Value::real) {
    out = v.d;
    return true;
  }
  std::string code;
  std::string_view b;
  if (!numpy_scalar(v, code, b)) return false;
  if (code == "f4" && b.size() == 4) out = load<float>(b.data());
  else if (code == "f8" && b.size() == 8) out = load<double>(b.data());
  else if (code == "f2" && b.size() == 2) out = half_to_float(load<std::uint16_t>(b.data()));
  else return false;
  return true;
}

}  // namespace ne::pickle
