// libFuzzer target: a pyskl annotation pickle through the bounded pickle reader and `prepare pyskl`
// (every annotation of the file into a scratch dataset folder; the pickle is read memory-mapped).
#include <cstdint>

#include "common/error.h"
#include "data/importers/pyskl.h"
#include "fuzz_util.h"

using namespace ne;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch() / "ann.pkl";
  fuzz::write_file(path, data, size);
  data::import::PysklOptions o;
  o.ann = path;
  o.out = fuzz::scratch() / "pyskl-out";
  o.max_frames = 64;  // bounds what a valid input may write
  o.normalize_2d = false;
  try {
    data::import::import_pyskl(o);
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
