#pragma once
// numpy values in a pickle (common/pickle.h): arrays as numpy pickles them - protocol 2-4's
// numpy.core.multiarray._reconstruct + BUILD(version, shape, dtype, fortran, raw bytes), protocol
// 5's numpy.core.numeric._frombuffer(bytes, dtype, shape, order) (numpy 2: numpy._core.*) - and
// numpy scalars (numpy.core.multiarray.scalar(dtype, bytes)). The raw bytes stay where the pickle
// holds them; the declared shape times the item size must equal their length exactly.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/pickle.h"

namespace ne::pickle {

struct NdArray {
  char kind = 'f';        // numpy's kind: 'f' float, 'i' signed, 'u' unsigned, 'b' bool
  int item_size = 4;      // bytes
  bool fortran = false;   // column-major data
  std::vector<std::int64_t> shape;
  std::string_view data;  // little-endian items, C order unless fortran
  std::int64_t numel() const;
  std::string dtype_str() const;  // "float32", "int64", ...
  std::string shape_str() const;  // "(2, 300, 17, 2)"
};

bool is_ndarray(const Value& v);
// `what` names the file and the field in every error (thrown through fail).
NdArray as_ndarray(const Value& v, const std::string& what, Fail fail);
// Items of a float array (f2, f4, f8) as float32, C order; fortran arrays are refused.
std::vector<float> to_float32(const NdArray& a, const std::string& what, Fail fail);

// An int, a bool or an integral numpy scalar (np.int64(3)); false otherwise.
bool as_int(const Value& v, std::int64_t& out);
// An int, a float or a numpy scalar of either kind; false otherwise.
bool as_double(const Value& v, double& out);

}  // namespace ne::pickle
