// libFuzzer target: .npy files (header dict + body) through npy::parse_header, MappedArray and
// npy::load, reading every row the map hands out.
#include <cstdint>
#include <vector>

#include "common/error.h"
#include "common/npy.h"
#include "fuzz_util.h"

using namespace ne;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    npy::parse_header(data, size, "fuzz.npy");
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  static const auto path = fuzz::scratch() / "input.npy";
  fuzz::write_file(path, data, size);
  try {
    npy::MappedArray m(path);
    for (std::int64_t i = 0; i < m.rows(); ++i) fuzz::touch(m.row_ptr(i), m.row_bytes());
    m.release_rows(0, m.rows());
    switch (m.header().dtype) {
      case npy::DType::f32: fuzz::touch(npy::load<float>(path).data(), 0); break;
      case npy::DType::f64: npy::load<double>(path); break;
      case npy::DType::i64: npy::load<std::int64_t>(path); break;
      case npy::DType::i32: npy::load<std::int32_t>(path); break;
      case npy::DType::u8: npy::load<std::uint8_t>(path); break;
      case npy::DType::b1: break;
    }
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
