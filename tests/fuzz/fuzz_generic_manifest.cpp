// libFuzzer target: a `prepare generic` manifest (data/importers/generic.h) through the dry run,
// which reads and checks the manifest and every sequence file it names exactly as the import does.
// Three valid 5-joint sequence files lie beside it (seq/s1_wave.csv, seq/s1_clap.csv,
// seq/s2_wave.csv, as in tests/import/data/generic). Manifests naming absolute paths or '..' are
// skipped (the fuzzer must not read /dev or the rest of the machine).
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

#include "fuzz_generic.h"

using namespace ne;

namespace {
const std::filesystem::path& dir() {
  static const auto d = [] {
    auto p = fuzz::scratch() / "generic";
    std::filesystem::create_directories(p / "seq");
    const std::string frame_a = "0 1.7 3  0 1.5 3  0 1 3  -0.3 1.3 3  0.3 1.3 3\n";
    const std::string frame_b = "0,1.7,3, 0,1.5,3, 0,1,3, -0.05,1.3,3, 0.05,1.3,3\n";
    for (const char* n : {"s1_wave", "s1_clap", "s2_wave"}) {
      std::ofstream f(p / "seq" / (std::string(n) + ".csv"));
      f << "# x y z per joint\n";
      for (int t = 0; t < 6; ++t) f << (t % 2 ? frame_a : frame_b);
    }
    return p;
  }();
  return d;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (text.find("..") != std::string::npos || text.find("\"/") != std::string::npos ||
      text.find("\\u") != std::string::npos)
    return 0;
  const auto manifest = dir() / "manifest.json";
  fuzz::write_file(manifest, data, size);
  fuzz::generic_dry_run(manifest);
  return 0;
}
