// libFuzzer target: a noisy-label file labels/<name>.npy as Dataset::noisy_labels reads it
// (the loader of `train --labels` / the pipeline), against a fixed 4-sample, 3-class dataset.
#include <cstdint>
#include <memory>
#include <vector>

#include "common/error.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "fuzz_util.h"

using namespace ne;

namespace {
const data::Dataset& dataset() {
  static std::unique_ptr<data::Dataset> ds = [] {
    const auto dir = fuzz::scratch() / "dataset";
    data::DatasetMeta meta;
    meta.name = "fuzz";
    meta.num_classes = 3;
    meta.channels = 1;
    meta.max_frames = 2;
    meta.persons = 1;
    meta.layout = ucla20_layout();
    data::DatasetWriter w(dir, meta);
    std::vector<float> sample(static_cast<std::size_t>(2 * 20), 1.0f);
    w.begin_split("train");
    for (int i = 0; i < 4; ++i) w.add(sample.data(), i % 3);
    w.end_split();
    w.finish();
    std::filesystem::create_directories(dir / "labels");
    auto d = std::make_unique<data::Dataset>(dir);
    d->split("train");
    return d;
  }();
  return *ds;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto& ds = dataset();
  fuzz::write_file(ds.dir() / "labels" / "fuzz.npy", data, size);
  try {
    auto y = ds.noisy_labels("fuzz");
    fuzz::touch(y.data(), y.size() * sizeof(y[0]));
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
