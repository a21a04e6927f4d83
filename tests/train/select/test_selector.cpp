// The global selector: union of per-modality small-loss fractions, per class, reuse.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <set>

#include "test_util.h"

#include "common/error.h"
#include "train/config.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "train/pipeline/ensemble.h"
#include "train/pipeline/stage_runner.h"
#include "train/engine/evaluator.h"
#include "train/engine/lr_schedule.h"
#include "train/methods/coteach.h"
#include "train/select/selector.h"
#include "train/engine/val_split.h"

using namespace ne;
using namespace ne::train;

TEST_CASE("global selection: union of each modality's lowest-loss fraction", "[unit][select]") {
  std::vector<std::vector<float>> losses = {{0.1f, 0.9f, 0.8f, 0.2f, 0.7f, 0.6f, 0.5f, 0.4f, 0.3f, 1.0f},
                                            {0.9f, 0.1f, 0.8f, 0.2f, 0.7f, 0.6f, 0.5f, 0.4f, 0.3f, 1.0f},
                                            {0.9f, 0.8f, 0.1f, 0.2f, 0.7f, 0.6f, 0.5f, 0.4f, 0.3f, 1.0f}};
  std::vector<std::vector<std::int64_t>> per;
  auto u = union_of_smallest(losses, 0.2, &per);  // int(0.2 * 10) = 2 per modality
  REQUIRE(per[0] == std::vector<std::int64_t>{0, 3});
  REQUIRE(per[1] == std::vector<std::int64_t>{1, 3});
  REQUIRE(per[2] == std::vector<std::int64_t>{2, 3});
  REQUIRE(u == std::vector<std::int64_t>{0, 1, 2, 3});
  REQUIRE(union_of_smallest(losses, 1.0).size() == 10);
}

TEST_CASE("global selection by votes: the samples at least min_votes modalities keep", "[unit][select]") {
  // joint keeps {0, 3, 4}, bone {1, 3, 4}, motion {2, 3}: 3 has three votes, 4 two, 0-2 one
  const std::vector<std::vector<std::int64_t>> per = {{0, 3, 4}, {1, 3, 4}, {2, 3}};
  CHECK(kept_by_votes(per, 6, 1) == std::vector<std::int64_t>{0, 1, 2, 3, 4});  // the union
  CHECK(kept_by_votes(per, 6, 2) == std::vector<std::int64_t>{3, 4});           // a majority of three
  CHECK(kept_by_votes(per, 6, 3) == std::vector<std::int64_t>{3});              // the intersection
  CHECK_THROWS_AS(kept_by_votes(per, 6, 0), ConfigError);
  CHECK_THROWS_WITH(kept_by_votes(per, 6, 4), Catch::Contains("must be in [1, 3]"));
  // the union of union_of_smallest's per-modality sets is what it returns
  std::vector<std::vector<float>> losses = {{0.1f, 0.9f, 0.8f, 0.2f}, {0.9f, 0.1f, 0.8f, 0.2f}};
  std::vector<std::vector<std::int64_t>> kept;
  const auto u = union_of_smallest(losses, 0.5, &kept);
  CHECK(u == kept_by_votes(kept, 4, 1));
  CHECK(kept_by_votes(kept, 4, 2) == std::vector<std::int64_t>{3});
}

TEST_CASE("global selection per class: each noisy label keeps its own lowest-loss fraction", "[unit][select]") {
  std::vector<std::vector<float>> losses = {{0.1f, 0.2f, 0.3f, 0.4f, 0.8f, 0.9f}};
  std::vector<std::int64_t> y = {0, 0, 0, 0, 1, 1};
  std::vector<std::vector<std::int64_t>> per;
  // int(0.5 * 6) = 3 of all: label 0 only; per class int(0.5 * 4) = 2 and int(0.5 * 2) = 1
  REQUIRE(union_of_smallest(losses, 0.5) == std::vector<std::int64_t>{0, 1, 2});
  REQUIRE(union_of_smallest(losses, 0.5, &per, &y) == std::vector<std::int64_t>{0, 1, 4});
  REQUIRE(per[0] == std::vector<std::int64_t>{0, 1, 4});
  REQUIRE(union_of_smallest(losses, 1.0, nullptr, &y).size() == 6);
  std::vector<std::int64_t> short_y = {0, 1};
  REQUIRE_THROWS(union_of_smallest(losses, 0.5, nullptr, &short_y));
}

TEST_CASE("a pipeline re-run reuses a selection only with the same experts, keep fraction and rule", "[unit][select]") {
  test::TempDir d("select-current");
  SelectConfig sc;
  sc.out_dir = d.path / "select";
  sc.experts = {{data::Modality::joint, {d.path / "j.pt", {}}}, {data::Modality::bone, {d.path / "b.pt", {}}}};
  sc.keep = 1.0 - 0.8;
  REQUIRE_FALSE(selection_is_current(sc));  // nothing there
  std::filesystem::create_directories(sc.out_dir);
  for (const auto& [m, e] : sc.experts) json::write_file(e.checkpoint, nlohmann::json::object());
  json::write_file(sc.out_dir / "select_report.json", nlohmann::json{{"keep", sc.keep}});  // written before per_class existed
  json::write_file(sc.out_dir / "clean_indices.npy", nlohmann::json::object());  // only its time counts here
  const auto t = std::filesystem::last_write_time(sc.out_dir / "clean_indices.npy");
  for (const auto& [m, e] : sc.experts) std::filesystem::last_write_time(e.checkpoint, t - std::chrono::seconds(10));
  nlohmann::json report;
  REQUIRE(selection_is_current(sc, &report));
  REQUIRE(report["keep"].get<double>() == sc.keep);  // the reused report, read once
  auto other = sc;
  other.keep = 0.3;
  nlohmann::json untouched = {{"x", 1}};
  REQUIRE_FALSE(selection_is_current(other, &untouched));
  REQUIRE(untouched == nlohmann::json{{"x", 1}});
  other = sc;
  other.per_class = true;
  REQUIRE_FALSE(selection_is_current(other));
  other = sc;
  other.min_votes = 2;  // another rule for the clean set; the report (written before min_votes) means 1
  REQUIRE_FALSE(selection_is_current(other));
  json::write_file(sc.out_dir / "select_report.json", nlohmann::json{{"keep", sc.keep}, {"min_votes", 2}});
  REQUIRE(selection_is_current(other));
  REQUIRE_FALSE(selection_is_current(sc));
  json::write_file(sc.out_dir / "select_report.json", nlohmann::json{{"keep", sc.keep}});
  // criterion knn: each modality's agreement file counts as well (missing or newer: stale)
  auto knn = sc;
  knn.criterion = SelectCriterion::knn;
  json::write_file(sc.out_dir / "select_report.json", nlohmann::json{{"keep", sc.keep}, {"criterion", "knn"}});
  REQUIRE_FALSE(selection_is_current(knn));  // no agreement files named
  for (auto& [m, e] : knn.experts) {
    e.knn_agreement = d.path / (std::string(data::modality_name(m)) + "-agreement.npy");
    json::write_file(e.knn_agreement, nlohmann::json::object());
    std::filesystem::last_write_time(e.knn_agreement, t - std::chrono::seconds(10));
  }
  REQUIRE(selection_is_current(knn));
  REQUIRE_FALSE(selection_is_current(sc));  // the report's criterion is knn now
  std::filesystem::last_write_time(knn.experts.at(data::Modality::bone).knn_agreement, t + std::chrono::seconds(10));
  REQUIRE_FALSE(selection_is_current(knn));
  json::write_file(sc.out_dir / "select_report.json", nlohmann::json{{"keep", sc.keep}});
  REQUIRE(selection_is_current(sc));
  std::filesystem::last_write_time(sc.experts.at(data::Modality::joint).checkpoint, t + std::chrono::seconds(10));  // a retrained expert
  REQUIRE_FALSE(selection_is_current(sc));
}

TEST_CASE("residual noise rate: the wrong labels a noise rate leaves in the clean set", "[unit][select]") {
  // NW-UCLA 50%, seed 1: 1020 samples, estimate 0.4717, clean set 718: 481.1 wrong, 302 left out
  CHECK(residual_noise_rate(1020, 0.4717, 718) == Approx((1020 * 0.4717 - 302) / 718.0));
  CHECK(residual_noise_rate(1020, 0.4717, 718) == Approx(0.2495).margin(1e-4));
  CHECK(residual_noise_rate(100, 0.5, 50) == 0.0);   // every wrong label left out
  CHECK(residual_noise_rate(100, 0.2, 50) == 0.0);   // more left out than wrong: not negative
  CHECK(residual_noise_rate(100, 0.3, 100) == Approx(0.3));  // nothing left out: the rate itself
  CHECK(residual_noise_rate(100, 0.3, 0) == 0.0);
  REQUIRE_THROWS_WITH(residual_noise_rate(100, 0.3, 101), Catch::Contains("101 of 100"));
  REQUIRE_THROWS_WITH(residual_noise_rate(100, 1.5, 50), Catch::Contains("outside [0, 1]"));
}
