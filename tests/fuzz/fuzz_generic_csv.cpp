// libFuzzer target: a `prepare generic` sequence file (one frame per line, persons x joints x
// channels numbers) through the dry run, under a fixed manifest: 2 persons x 3 joints x 3 channels,
// one training and one test sample, both reading the fuzzed file.
#include <cstdint>
#include <cstdlib>
#include <fstream>

#include "fuzz_generic.h"

using namespace ne;

namespace {
const std::filesystem::path& dir() {
  static const auto d = [] {
    auto p = fuzz::scratch() / "generic-csv";
    std::filesystem::create_directories(p);
    std::ofstream f(p / "manifest.json");
    f << R"({"name": "fuzz", "class_names": ["a", "b"], "channels": 3, "persons": 2,
  "skeleton": {"name": "three", "num_joints": 3, "center": 0, "index_base": 0, "edges": [[0, 1], [2, 0]]},
  "split_by": {"key": "subject", "train": [1], "test": [2]},
  "samples": [{"name": "x1", "file": "seq.csv", "label": 0, "subject": 1},
              {"name": "x2", "file": "seq.csv", "label": 1, "subject": 2}]})";
    return p;
  }();
  return d;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::write_file(dir() / "seq.csv", data, size);
  fuzz::generic_dry_run(dir() / "manifest.json");
  return 0;
}
