// Audit test (issue 28): report_test_best only reports; it never changes which checkpoint a run
// hands on, nor its weights.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include "common/json_util.h"
#include "models/checkpoint_io.h"
#include "test_util.h"

using namespace ne;

TEST_CASE("report_test_best changes no checkpoint: the same expert weights and best-val epoch with and without it",
          "[smoke][config]") {
  const auto ds = test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 6 --frames 32 --min-length 24 "
                                      "--max-length 32 --persons 1 --distractor-prob 0");
  test::TempDir d("ne-rtb");
  const std::string common = "train --threads 1 --dataset " + ds + " --noise 0.5 --base-channels 8 --window 16 "
                             "--batch-size 16 --epochs 3 --set val_fraction=0.2 --out " + d.path.string();
  const auto plain = test::run_cli(common + " --name plain");
  INFO(plain.output);
  REQUIRE(plain.code == 0);
  const auto with = test::run_cli(common + " --name with --report-test-best");
  INFO(with.output);
  REQUIRE(with.code == 0);
  const auto a = json::read_file(d.path / "plain/result.json"), b = json::read_file(d.path / "with/result.json");
  CHECK(a["nets"][0]["best_epoch"] == b["nets"][0]["best_epoch"]);
  CHECK(a["best_val"]["top1"] == b["best_val"]["top1"]);
  CHECK(!a.contains("test_best"));
  CHECK(b.contains("test_best"));  // it did report
  auto ma = models::load_classifier(d.path / "plain/expert.pt", torch::kCPU).second;
  auto mb = models::load_classifier(d.path / "with/expert.pt", torch::kCPU).second;
  auto pb = mb->named_parameters(true);
  for (auto& p : ma->named_parameters(true)) {
    INFO(p.key());
    REQUIRE(torch::equal(p.value(), pb[p.key()]));
  }
}
