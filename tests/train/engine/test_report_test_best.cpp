// Audit test (issue 28): report_test_best only reports; it never changes which checkpoint a run
// hands on, nor its weights.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include "common/json_util.h"
#include "train/engine/train_twice.h"

using namespace ne;

TEST_CASE("report_test_best changes no checkpoint: the same expert weights and best-val epoch with and without it",
          "[smoke][config]") {
  test::TempDir d("ne-rtb");
  const auto t = test::train_twice(d, "--epochs 3 --set val_fraction=0.2", "--report-test-best");
  const auto a = json::read_file(d.path / "plain/result.json"), b = json::read_file(d.path / "with/result.json");
  CHECK(a["nets"][0]["best_epoch"] == b["nets"][0]["best_epoch"]);
  CHECK(a["best_val"]["top1"] == b["best_val"]["top1"]);
  CHECK(!a.contains("test_best"));
  CHECK(b.contains("test_best"));  // it did report
  test::require_same_expert(t);
}
