// train --recompute through the binary (issue 30): the config key reaches the models, and a
// co-teaching run with it hands on the same weights and metrics as the run without it.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <fstream>
#include <sstream>

#include "common/json_util.h"
#include "train/engine/train_twice.h"

using namespace ne;

namespace {
std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
}  // namespace

TEST_CASE("train --recompute: the same metrics and expert weights as without it, and the run says it is on",
          "[smoke][recompute]") {
  test::TempDir d("ne-recompute");
  const auto t = test::train_twice(d, "--method coteach --epochs 2", "--recompute");
  const auto &plain = t.plain, &with = t.with;
  CHECK_THAT(with.output, Catch::Contains("activations recomputed"));
  CHECK_THAT(plain.output, !Catch::Contains("activations recomputed"));
  CHECK(json::read_file(d.path / "with/config.json")["recompute"] == true);
  CHECK(!json::read_file(d.path / "plain/config.json").contains("recompute"));  // off is stored as absent
  // per-epoch losses and accuracies, to the digit (timings aside)
  auto strip = [](nlohmann::json j) {
    for (const char* k : {"epoch_s", "samples_per_s"}) j.erase(k);
    return j;
  };
  std::istringstream a(read_text(d.path / "plain/metrics.jsonl")), b(read_text(d.path / "with/metrics.jsonl"));
  std::string la, lb;
  int lines = 0;
  while (std::getline(a, la)) {
    REQUIRE(std::getline(b, lb));
    CHECK(strip(nlohmann::json::parse(la)) == strip(nlohmann::json::parse(lb)));
    ++lines;
  }
  CHECK(lines == 2);
  test::require_same_expert(t);
}
