// Co-teaching's per-batch pick with the kNN label term (method.small_loss_knn): the rank is the
// loss + knn_weight x -log((a k + 1) / (k + C)), a the label's kNN agreement.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <cmath>
#include <fstream>

#include "common/error.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "test_util.h"
#include "train/methods/coteach.h"

using namespace ne;

TEST_CASE("the kNN label term: -log((a k + 1) / (k + C)) per row, a bad file named", "[unit][coteach]") {
  test::TempDir d("ne-knn-term");
  npy::save(d / "a.npy", std::vector<float>{0.0f, 0.5f, 1.0f});
  const auto t = train::knn_label_nll(d / "a.npy", 3, 20, 10);
  REQUIRE(t.numel() == 3);
  CHECK(t[0].item<float>() == Approx(std::log(30.0)));         // no neighbour agrees: -log(1/30)
  CHECK(t[1].item<float>() == Approx(-std::log(11.0 / 30.0)));  // 10 of 20
  CHECK(t[2].item<float>() == Approx(-std::log(21.0 / 30.0)));  // all 20
  CHECK_THROWS_WITH(train::knn_label_nll(d / "a.npy", 4, 20, 10),
                    Catch::Contains("a.npy: 3 kNN agreements for a training split of 4 rows"));
  npy::save(d / "bad.npy", std::vector<float>{0.2f, 1.5f});
  CHECK_THROWS_WITH(train::knn_label_nll(d / "bad.npy", 2, 20, 10), Catch::Contains("row 1: kNN agreement 1.5"));
}

TEST_CASE("co-teaching with a decisive kNN term keeps only the samples the neighbours vouch for", "[smoke][coteach]") {
  // an oracle agreement file (1 where the given label is the true one, else 0) at weight 100
  // outweighs any loss, so a batch keeps its clean samples first: with 4 of 16 kept at 50% noise
  // a batch has fewer than 4 clean ones rarely (the expected kept precision is ~0.99); the loss
  // alone (one epoch from scratch) keeps about the labels' mix
  const auto ds_dir = test::synth_dataset("--classes 4");
  const auto& dir = test::process_dir("ne-coteach-knn");
  REQUIRE(test::run_cli("noise --dataset " + ds_dir + " --type symmetric --ratio 0.5 --seed 4 --name knn50").code == 0);
  data::Dataset ds(ds_dir);
  const auto given = ds.noisy_labels("knn50");
  const auto& truth = ds.split("train").labels();
  std::vector<float> oracle(given.size());
  for (std::size_t i = 0; i < given.size(); ++i) oracle[i] = given[i] == truth[i] ? 1.0f : 0.0f;
  npy::save(dir / "oracle.npy", oracle);
  auto train = [&](const std::string& name, const std::string& knn) {
    const auto cfg = dir / (name + ".json");
    std::ofstream(cfg) << R"({"dataset": ")" << ds_dir << R"(", "labels": "knn50", "out": ")" << dir.path.string()
                       << R"(", "name": ")" << name << R"(", "epochs": 1, "batch_size": 16, "val_fraction": 0,
      "model": {"base_channels": 8}, "data": {"window": 16, "min_crop": 16},
      "method": {"name": "coteach", "forget_rate": 0.75, "num_gradual": 1)" << knn << "}}";
    const auto r = test::run_cli("train --config " + cfg.string() + " --quiet");
    INFO(r.output);
    REQUIRE(r.code == 0);
    std::ifstream m(dir / name / "metrics.jsonl");
    std::string line;
    REQUIRE(std::getline(m, line));
    return nlohmann::json::parse(line);
  };
  const auto with = train("with-knn", R"(, "small_loss_knn": ")" + (dir / "oracle.npy").string() + R"(", "knn_weight": 100)");
  INFO(with.dump());
  CHECK(with["kept_fraction"][0].get<double>() == Approx(0.25).margin(0.02));
  CHECK(with["kept_precision"][0].get<double>() >= 0.95);
  CHECK(with["kept_precision"][1].get<double>() >= 0.95);
  const auto without = train("loss-only", "");
  INFO(without.dump());
  CHECK(without["kept_precision"][0].get<double>() < with["kept_precision"][0].get<double>() - 0.2);
  // a file of the wrong length is refused naming it
  npy::save(dir / "short.npy", std::vector<float>(3, 1.0f));
  const auto cfg = dir / "short.json";
  std::ofstream(cfg) << R"({"dataset": ")" << ds_dir << R"(", "labels": "knn50", "out": ")" << dir.path.string()
                     << R"(", "name": "short", "epochs": 1, "method": {"name": "coteach", "small_loss_knn": ")"
                     << (dir / "short.npy").string() << R"("}})";
  const auto r = test::run_cli("train --config " + cfg.string() + " --quiet");
  CHECK(r.code != 0);
  CHECK_THAT(r.output, Catch::Contains("short.npy: 3 kNN agreements for a training split of"));
}
