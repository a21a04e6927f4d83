// libFuzzer target: .npz archives (zip container via libzip, stored or deflated .npy members)
// through NpzReader: every member is opened and all its rows are read.
#include <cstdint>
#include <vector>

#include "common/error.h"
#include "data/importers/npz_reader.h"
#include "fuzz_util.h"

using namespace ne;
namespace imp = ne::data::import;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch() / "input.npz";
  fuzz::write_file(path, data, size);
  try {
    imp::NpzReader r(path);
    for (const auto& key : r.keys()) {
      if (!r.has(key)) continue;
      try {
        auto m = r.open(key);
        std::vector<std::uint8_t> row(m->row_bytes());
        for (std::int64_t i = 0; i < m->rows(); ++i) m->read_rows(row.data(), 1);
      } catch (const Error& e) {
        fuzz::rejected(e);
      }
    }
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
