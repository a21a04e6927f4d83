// Outputs pinned across refactors: the exact noisy labels `noise` writes for a fixed synthetic
// dataset and seed (integer logic only, so the same on every machine). The values were written by
// the binary before the engine was restructured into engine/ methods/ select/ pipeline/ (commit
// 871502c); selection and evaluation on fixed losses/scores are pinned in tests/train.
#include <catch2/catch.hpp>

#include <vector>

#include "common/npy.h"
#include "test_util.h"

using namespace ne;

TEST_CASE("noise: symmetric and asymmetric labels for a fixed dataset and seed are pinned", "[smoke][cli][pinned]") {
  test::TempDir dir("ne-pin");
  const auto ds = (dir / "ds").string();
  auto s = test::run_cli("synth --out " + ds +
                         " --classes 5 --subjects 4 --views 2 --reps 3 --frames 32 --min-length 24 --max-length 32 --quiet");
  INFO(s.output);
  REQUIRE(s.code == 0);
  const std::vector<std::int64_t> sym = {1, 0, 0, 1, 1, 0, 2, 2, 2, 4, 4, 3, 4, 4, 1, 0, 0, 1, 0, 1,
                                         2, 3, 2, 1, 2, 3, 3, 0, 4, 3, 3, 2, 0, 1, 0, 1, 2, 4, 3, 3,
                                         3, 3, 1, 4, 1, 2, 1, 4, 1, 1, 1, 2, 2, 0, 3, 3, 3, 4, 4, 4};
  const std::vector<std::int64_t> asym = {1, 0, 0, 1, 1, 4, 2, 2, 2, 4, 4, 3, 4, 4, 1, 0, 0, 1, 2, 1,
                                          0, 3, 2, 3, 2, 3, 3, 0, 4, 3, 1, 1, 0, 1, 3, 1, 2, 3, 0, 3,
                                          3, 3, 0, 4, 0, 4, 3, 1, 1, 1, 1, 2, 2, 3, 3, 3, 3, 4, 4, 4};
  for (auto [type, want] : {std::pair<std::string, std::vector<std::int64_t>>{"symmetric", sym}, {"asymmetric", asym}}) {
    auto n = test::run_cli("noise --dataset " + ds + " --type " + type + " --ratio 0.4 --seed 7 --name " + type);
    INFO(n.output);
    REQUIRE(n.code == 0);
    REQUIRE(n.output.find("realised rate 0.4000") != std::string::npos);
    REQUIRE(npy::load<std::int64_t>(std::filesystem::path(ds) / "labels" / (type + ".npy")) == want);
  }
}
