// libFuzzer target: one NW-UCLA all_sqe JSON sample through read_ucla_sequence (written as
// a01_s01_e00_v01.json, so a valid input has file_name "a01_s01_e00_v01" and label 1).
#include <cstdint>

#include "common/error.h"
#include "data/importers/nw_ucla.h"
#include "fuzz_util.h"

using namespace ne;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch() / "a01_s01_e00_v01.json";
  fuzz::write_file(path, data, size);
  try {
    auto s = data::import::read_ucla_sequence(path);
    fuzz::touch(s.tvc.data(), s.tvc.size() * sizeof(float));
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
