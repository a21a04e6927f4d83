// libFuzzer target: a dataset folder's meta.json through DatasetMeta::load; a meta that loads
// must survive to_json -> from_json unchanged.
#include <cstdint>
#include <cstdlib>

#include "common/error.h"
#include "data/meta.h"
#include "fuzz_util.h"

using namespace ne;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto dir = fuzz::scratch() / "dataset";
  static const bool made = std::filesystem::create_directories(dir);
  (void)made;
  fuzz::write_file(dir / "meta.json", data, size);
  try {
    auto m = data::DatasetMeta::load(dir);
    const auto j = m.to_json();
    if (data::DatasetMeta::from_json(j, "round trip").to_json() != j) std::abort();
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
