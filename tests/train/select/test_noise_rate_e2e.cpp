// Through the binary on a small synthetic set with 50% symmetric noise (true rate known):
// `train --forget-rate auto` estimates the noise rate after the warm-up without the truth, and
// `suspects` ranks the mislabelled samples first and writes a label file that trains.
#include <catch2/catch.hpp>

#include <fstream>

#include "common/json_util.h"
#include "common/npy.h"
#include "test_util.h"

using namespace ne;

TEST_CASE("forget-rate auto estimates the noise rate, suspects finds the wrong labels, the relabelled file trains",
          "[e2e][noise-rate][suspects]") {
  test::TempDir dir("ne-nr");
  const auto ds = test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 24 --frames 32 --min-length 24 "
                                      "--max-length 32 --persons 1 --jitter 0.004 --fidget 0.04 --drop-prob 0 --distractor-prob 0");
  const std::string common = " --dataset " + ds + " --base-channels 8 --batch-size 16 --window 32 --threads 1 --out " +
                             dir.path.string() + " --quiet";
  auto tr = test::run_cli("train --noise 0.5 --method coteach --forget-rate auto --warmup-epochs 8 --epochs 12 --name ct" + common);
  INFO(tr.output);
  REQUIRE(tr.code == 0);
  const auto res = json::read_file(dir / "ct" / "result.json");
  REQUIRE(res.contains("noise_rate_estimate"));
  const auto& e = res["noise_rate_estimate"];
  const double truth = json::read_file(std::filesystem::path(ds) / "labels" / "symmetric-0.50-seed1.json")["realised_rate"];
  CHECK(e["value"].get<double>() == Approx(truth).margin(0.05));
  CHECK(e["low"].get<double>() <= e["value"].get<double>());
  CHECK(e["high"].get<double>() >= e["value"].get<double>());
  CHECK(e["epoch"] == 8);
  CHECK(e.contains("loss_mixture"));
  // the estimate became tau: the metrics of the co-teaching epochs report it
  std::ifstream metrics(dir / "ct" / "metrics.jsonl");
  std::string line, last;
  while (std::getline(metrics, line)) last = line;
  CHECK(nlohmann::json::parse(last)["tau"].get<double>() == Approx(e["value"].get<double>()));
  // the estimate's inputs are written beside it
  CHECK(npy::load<float>(dir / "ct" / "noise_rate_losses.npy").size() ==
        npy::load<std::int64_t>(dir / "ct" / "noise_rate_index.npy").size());

  // suspects: the top of the ranking is mostly the mislabelled samples (base rate 0.5)
  auto su = test::run_cli("suspects " + (dir / "ct").string() + " --write-labels relab --threshold 0.4 --no-draw --threads 1");
  INFO(su.output);
  REQUIRE(su.code == 0);
  const auto rep = json::read_file(dir / "ct" / "suspects.json");
  CHECK(rep["truth"]["base_rate"].get<double>() == Approx(truth));
  CHECK(rep["truth"]["precision_at_k"]["50"].get<double>() >= truth + 0.3);
  CHECK(rep["truth"]["precision_flagged"].get<double>() > truth + 0.1);
  CHECK(rep["flagged"].get<int>() > 50);
  std::ifstream csv(dir / "ct" / "suspects.csv");
  std::string header;
  std::getline(csv, header);
  CHECK(header.find("index,name,given_label,proposed_label,confidence") != std::string::npos);
  int rows = 0;
  while (std::getline(csv, line)) ++rows;
  CHECK(rows == 384);  // every training sample, most suspect first
  CHECK(std::filesystem::exists(dir / "ct" / "suspects.html"));
  // the relabelled file changes flagged labels only and trains like any label file
  const auto lj = json::read_file(std::filesystem::path(ds) / "labels" / "relab.json");
  CHECK(lj["changed"].get<int>() > 0);
  CHECK(lj["changed"].get<int>() <= rep["flagged"].get<int>());
  auto ce = test::run_cli("train --labels relab --epochs 1 --name ce-relab" + common);
  INFO(ce.output);
  CHECK(ce.code == 0);
  CHECK(json::read_file(dir / "ce-relab" / "config.json")["labels"] == "relab");
  // a directory with no experts is refused by name
  auto bad = test::run_cli("suspects " + ds);
  CHECK(bad.code != 0);
  CHECK_THAT(bad.output, Catch::Contains("nothing to score"));
}
