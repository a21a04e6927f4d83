// Benchmark, hidden from the default run: `test_import "[.bench]"`. Prints the parse time per
// file (and the full per-file pipeline without output) on the 21 real NTU files, repeated.
#include <catch2/catch.hpp>

#include <chrono>
#include <cstdlib>
#include <iostream>

#include "data/importers/ntu_denoise.h"
#include "data/importers/ntu_skeleton.h"
#include "test_util.h"

namespace imp = ne::data::import;

TEST_CASE("benchmark: NTU parse and preprocessing time per file", "[.bench]") {
  const auto dir = std::filesystem::path(NE_SHARED_DATA) / "ntu-rgbd-60-raw-samples/nturgb+d_skeletons";
  if (!std::filesystem::exists(dir)) {
    WARN("skipped: " << dir << " is absent");
    return;
  }
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files.push_back(e.path());
  const int reps = std::getenv("REPS") ? std::atoi(std::getenv("REPS")) : 20;
  using clk = std::chrono::steady_clock;
  std::size_t sink = 0;
  auto t0 = clk::now();
  for (int r = 0; r < reps; ++r)
    for (const auto& f : files) sink += imp::read_ntu_skeleton(f).bodies.size();
  auto t1 = clk::now();
  std::vector<float> out(3 * 300 * 25 * 2);
  for (int r = 0; r < reps; ++r)
    for (const auto& f : files) {
      auto s = imp::read_ntu_skeleton(f);
      auto a = imp::ntu_denoise(s, f.string());
      imp::ntu_center(a, f.string());
      imp::ntu_to_sample(a, 300, imp::NtuPad::zeros, out.data(), f.string());
      sink += static_cast<std::size_t>(out[0] != 0);
    }
  auto t2 = clk::now();
  const double n = static_cast<double>(reps * files.size());
  std::cout << "files " << files.size() << " x " << reps << ": parse_ms_per_file "
            << std::chrono::duration<double, std::milli>(t1 - t0).count() / n << " pipeline_ms_per_file "
            << std::chrono::duration<double, std::milli>(t2 - t1).count() / n << " (" << sink << ")\n";
}
