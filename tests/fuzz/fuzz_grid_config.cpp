// libFuzzer target: a grid config (configs/grid-*.json) through GridConfig::load, the entry point
// of `noiseerasar grid` (json::read_file, then from_json). Run from the repository root so that a
// "base" such as configs/demo.json resolves.
#include <cstdint>

#include "common/error.h"
#include "experiments/grid_config.h"
#include "fuzz_util.h"

using namespace ne;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch() / "grid.json";
  fuzz::write_file(path, data, size);
  try {
    auto g = experiments::GridConfig::load(path, "/nonexistent/grid-out");
    for (const auto& c : g.cells) (void)c.coords();
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
