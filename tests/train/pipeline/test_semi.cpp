// The semi-supervised round (PipelineConfig::semi, pipeline/pseudo_labels.h): pseudo-labels for the
// rejected samples the MoE is confident about, the Trainer's split_labels (the hold-out drawn by
// and scored on the run's labels while the method learns from others), and `run` with a semi
// section: the pseudo node, semi-<modality> stages, moe-semi as the row noiseerasar+semi and a
// verdict candidate, reuse on rerun, refusals.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>

#include "common/error.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "data/dataset.h"
#include "list_stages_util.h"
#include "test_util.h"
#include "train/engine/observer.h"
#include "train/engine/trainer.h"
#include "train/engine/val_split.h"
#include "train/methods/factory.h"
#include "train/pipeline/pseudo_labels.h"

using namespace ne;
using namespace ne::train;

TEST_CASE("pseudo-labels: the clean set keeps its labels, a rejected sample takes the top class at >= threshold",
          "[unit][semi]") {
  // 5 samples, 3 classes; clean = {0, 3}
  const std::vector<float> probs = {0.02f, 0.03f, 0.95f,  // 0: clean, its given label kept unless refurbish
                                    0.02f, 0.03f, 0.95f,  // 1: rejected, confident: class 2
                                    0.5f, 0.3f, 0.2f,     // 2: rejected, 0.5 < 0.9: left out
                                    0.3f, 0.3f, 0.4f,     // 3: clean
                                    0.05f, 0.9f, 0.05f};  // 4: rejected, exactly at the threshold: class 1
  const std::vector<std::int64_t> given = {0, 1, 1, 2, 0}, truth = {2, 2, 0, 2, 0}, clean = {0, 3};
  const auto p = pseudo_labels(probs, 3, given, clean, 0.9);
  CHECK(p == std::vector<std::int64_t>{0, 2, kNoPseudoLabel, 2, 1});
  const auto t = pseudo_training(p, given);
  CHECK(t.positions == std::vector<std::int64_t>{0, 1, 3, 4});
  CHECK(t.labels == std::vector<std::int64_t>{0, 2, 1, 2, 1});  // row 2 keeps its given label, outside positions
  const auto rep = pseudo_report(p, given, truth, clean, 0.9);
  CHECK(rep["clean"]["size"] == 2);
  CHECK(rep["clean"]["label_precision"].get<double>() == Approx(0.5));  // 0's given label is wrong
  CHECK(rep["pseudo"]["size"] == 2);
  CHECK(rep["pseudo"]["label_precision"].get<double>() == Approx(0.5));  // 1 right (class 2), 4 wrong (1 vs 0)
  CHECK(rep["left_out"]["size"] == 1);
  CHECK(rep["left_out"]["label_precision"].get<double>() == Approx(0.0));  // its given 1, the truth 0
  CHECK(rep["flipped"] == 2);
  CHECK(rep["trained"]["size"] == 4);
  CHECK(rep["trained"]["label_precision"].get<double>() == Approx(0.5));
  CHECK(rep["refurbished"]["size"] == 0);
  // refurbish: the clean sample the MoE is sure of takes its class (here the right one); the
  // unsure clean sample 3 keeps its label
  const auto r = pseudo_labels(probs, 3, given, clean, 0.9, true);
  CHECK(r == std::vector<std::int64_t>{2, 2, kNoPseudoLabel, 2, 1});
  const auto rr = pseudo_report(r, given, truth, clean, 0.9);
  CHECK(rr["refurbished"]["size"] == 1);
  CHECK(rr["refurbished"]["right_now"] == 1);
  CHECK(rr["refurbished"]["right_before"] == 0);
  CHECK(rr["clean"]["label_precision"].get<double>() == Approx(1.0));
  CHECK(rr["trained"]["label_precision"].get<double>() == Approx(0.75));
  CHECK(pseudo_training(r, given).labels == std::vector<std::int64_t>{2, 2, 1, 2, 1});
  // threshold 0: every rejected sample is labelled; 1: only a certain one
  CHECK(pseudo_labels(probs, 3, given, clean, 0.0) == std::vector<std::int64_t>{0, 2, 0, 2, 1});
  CHECK(pseudo_labels(probs, 3, given, clean, 1.0) == std::vector<std::int64_t>{0, kNoPseudoLabel, kNoPseudoLabel, 2, kNoPseudoLabel});
  // refusals
  CHECK_THROWS_AS(pseudo_labels(probs, 3, given, clean, 1.5), ConfigError);
  CHECK_THROWS_AS(pseudo_labels({0.5f, 0.5f}, 3, given, clean, 0.9), Error);
  CHECK_THROWS_AS(pseudo_labels(probs, 3, given, {7}, 0.9), Error);
  auto bad = probs;
  bad[3] = bad[4] = bad[5] = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(pseudo_labels(bad, 3, given, clean, 0.9), DataError);
  CHECK_THROWS_AS(pseudo_training({0, 1}, given), Error);
}

namespace {
// What the Trainer hands its observers at the start: the hold-out's positions and labels (one pass
// of the validation loader), the training positions and the labels learned from.
struct Seen : TrainObserver {
  std::vector<std::int64_t> val_pos, val_y, train_pos, train_labels;
  void on_start(const TrainContext& ctx, int) override {
    train_pos = ctx.train_positions;
    train_labels = ctx.train_labels;
    REQUIRE(ctx.val_loader);
    ctx.val_loader->start_epoch(0);
    while (auto b = ctx.val_loader->next())
      for (std::int64_t i = 0; i < b->index.size(0); ++i) {
        val_pos.push_back(b->index[i].item<std::int64_t>());
        val_y.push_back(b->y[i].item<std::int64_t>());
      }
    std::vector<std::size_t> order(val_pos.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](auto a, auto b) { return val_pos[a] < val_pos[b]; });
    std::vector<std::int64_t> p, y;
    for (auto i : order) p.push_back(val_pos[i]), y.push_back(val_y[i]);
    val_pos = p, val_y = y;
  }
};
}  // namespace

TEST_CASE("trainer split_labels: the hold-out is drawn by and scored on them while the method learns from train_labels",
          "[smoke][semi]") {
  const auto path = test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 6 --frames 32 --min-length 24 "
                                        "--max-length 32 --persons 1 --distractor-prob 0");
  const data::Dataset d(path);
  const auto given = d.split("train").labels();
  const auto N = static_cast<std::int64_t>(given.size());
  std::vector<std::int64_t> other(N), subset;
  for (std::int64_t i = 0; i < N; ++i) {
    other[i] = (given[i] + 1 + i % 3) % 4;  // a different label everywhere, not a relabelling of classes
    if (i % 2 == 0) subset.push_back(i);
  }
  test::TempDir dir("ne-semi-split");
  TrainConfig cfg;
  cfg.dataset = path;
  cfg.out = dir.path.string();
  cfg.epochs = 1;
  cfg.batch_size = 8;
  cfg.val_fraction = 0.25;
  cfg.model.base_channels = 8;
  cfg.data.window = 16;
  cfg.method.name = MethodKind::ce;
  const bool with_split = GENERATE(true, false);
  cfg.name = with_split ? "split" : "plain";
  TrainSetup s;
  s.factory = make_method;
  s.subset = subset;
  s.train_labels = other;
  if (with_split) s.split_labels = given;
  RunOptions ro;
  auto seen = std::make_shared<Seen>();
  ro.observers.push_back(seen);
  Trainer(cfg, ro, s).run();
  const auto vs = make_val_split(with_split ? given : other, 4, cfg.val_fraction, cfg.seed);
  REQUIRE_FALSE(vs.val.empty());
  CHECK(seen->val_pos == vs.val);
  std::vector<std::int64_t> want_y, want_train;
  for (auto i : vs.val) want_y.push_back(with_split ? given[i] : other[i]);
  CHECK(seen->val_y == want_y);
  for (auto i : vs.train)
    if (i % 2 == 0) want_train.push_back(i);
  CHECK(seen->train_pos == want_train);
  CHECK(seen->train_labels == other);
  if (with_split) {  // the two draws differ, so the check above is not vacuous
    CHECK(vs.val != make_val_split(other, 4, cfg.val_fraction, cfg.seed).val);
    s.split_labels = {0, 1};
    cfg.name = "short";
    CHECK_THROWS_AS(Trainer(cfg, RunOptions{}, s).run(), ConfigError);
  }
}

namespace {
std::filesystem::path semi_config(const test::TempDir& d, const std::string& ds, double threshold, bool pretrain) {
  const auto cfg = d / "semi.json";
  std::ofstream(cfg) << R"({"name": "semi", "dataset": ")" << ds << R"(", "out": ")" << (d / "runs").string() << R"(",
      "noise": {"type": "symmetric", "ratio": 0.5, "seed": 1}, "methods": ["noiseerasar"], "modalities": ["joint", "bone"],
      "ensemble": {"weights": [0.6, 0.6]},
      "train": {"epochs": 1, "batch_size": 16, "model": {"base_channels": 8}, "data": {"window": 16, "min_crop": 16},
                "schedule": {"kind": "step", "warmup_epochs": 0, "steps": [1]}},
      "coteach": {"method": {"warmup_epochs": 0}},
      "moe": {"gate_base_channels": 8, "train": {"epochs": 1, "batch_size": 16}},)"
                     << (pretrain ? R"("pretrain": {"out": ")" + (d / "encoders").string() +
                                        R"(", "knn_k": 5, "baselines": false, "train": {"epochs": 1, "batch_size": 16, "pretrain": {"queue": 32, "knn_every": 0}}},)"
                                  : std::string())
                     << R"("semi": {"moe": {"unfreeze_experts": true}, "threshold": )" << threshold << "}}";
  return cfg;
}
}  // namespace

TEST_CASE("run with semi: pseudo-labels, semi-<modality> on the clean set plus them, moe-semi a verdict candidate, reused",
          "[e2e][semi]") {
  test::TempDir d("ne-semi");
  const auto ds = test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 8 --frames 32 --min-length 24 "
                                      "--max-length 32 --persons 1 --jitter 0.004 --distractor-prob 0");
  const auto cfg = semi_config(d, ds, 0.0, true);
  const auto first = test::run_cli("run --threads 1 --seed 1 --config " + cfg.string());
  INFO(first.output);
  REQUIRE(first.code == 0);
  const auto root = d / "runs" / "semi-seed1";
  const auto summary = json::read_file(root / "summary.json");
  std::set<std::string> methods;
  for (const auto& r : summary["rows"]) methods.insert(r["method"].get<std::string>());
  CHECK(methods.count("noiseerasar+semi") == 1);
  CHECK(methods.count("semi") == 1);
  REQUIRE(summary.contains("verdict"));
  CHECK(summary["verdict"]["val_acc"].contains("noiseerasar+semi"));
  CHECK(summary["verdict"]["val_acc"].contains("noiseerasar"));
  // threshold 0: every rejected sample is pseudo-labelled, so the round trains on the whole split
  const auto rep = json::read_file(root / "pseudo" / "pseudo_report.json");
  const auto clean = npy::load<std::int64_t>(root / "select" / "clean_indices.npy");
  const auto pseudo = npy::load<std::int64_t>(root / "pseudo" / "pseudo_labels.npy");
  const auto given = npy::load<std::int64_t>(std::filesystem::path(ds) / "labels" / "symmetric-0.50-seed1.npy");
  CHECK(rep["clean"]["size"] == clean.size());
  CHECK(rep["trained"]["size"].get<std::size_t>() == pseudo.size());
  CHECK(rep["left_out"]["size"] == 0);
  CHECK(rep["refurbish"] == false);
  CHECK(rep["refurbished"]["size"] == 0);
  REQUIRE(pseudo.size() == given.size());
  for (auto i : clean) CHECK(pseudo[i] == given[i]);
  for (auto v : pseudo) CHECK((v >= 0 && v < 4));
  // each semi stage: ce warm-started from its modality's encoder; moe-semi's experts are theirs
  for (const std::string m : {"joint", "bone"}) {
    const auto c = json::read_file(root / ("semi-" + m) / "config.json");
    CHECK(c["method"]["name"] == "ce");
    CHECK(c["modality"] == m);
    CHECK_THAT(c["init_from"].get<std::string>(), Catch::Contains("-" + m + "-"));
    CHECK(std::filesystem::exists(root / "moe-semi" / ("expert_" + m + ".pt")));
  }
  // semi.moe: moe-semi's recipe is the moe section's with those keys instead
  CHECK(json::read_file(root / "moe" / "moe_config.json")["moe"]["unfreeze_experts"] == false);
  CHECK(json::read_file(root / "moe-semi" / "moe_config.json")["moe"]["unfreeze_experts"] == true);
  CHECK(json::read_file(root / "moe-semi" / "moe_config.json")["moe"]["gate_base_channels"] == 8);
  // a second run reuses everything; a new threshold redoes the pseudo-labels and the round after them
  const auto again = test::run_cli("run --threads 1 --seed 1 --config " + cfg.string());
  INFO(again.output);
  REQUIRE(again.code == 0);
  CHECK_THAT(again.output, Catch::Contains("stage pseudo: done already") && Catch::Contains("stage semi-joint: done already") &&
                               Catch::Contains("stage moe-semi: done already"));
  semi_config(d, ds, 1.0, true);
  const auto third = test::run_cli("run --threads 1 --seed 1 --config " + cfg.string());
  INFO(third.output);
  REQUIRE(third.code == 0);
  CHECK_THAT(third.output, !Catch::Contains("stage semi-joint: done already"));
  CHECK(json::read_file(root / "pseudo" / "pseudo_report.json")["threshold"] == 1.0);
}

TEST_CASE("run config: semi.threshold outside [0, 1] and semi without noiseerasar are refused naming the key",
          "[smoke][semi][config]") {
  test::TempDir d("ne-semi-cfg");
  const auto ds = test::synth_dataset("--classes 4");
  auto list = [&](const std::string& name, const std::string& body) {
    return test::list_stages(d, name, ds, R"("noise": {"type": "symmetric", "ratio": 0.5}, )" + body);
  };
  const auto ok = list("ok", R"("semi": {"threshold": 0.8})");
  INFO(ok.output);
  REQUIRE(ok.code == 0);
  CHECK_THAT(test::stage_line(ok.output, "pseudo"), Catch::Contains("moe, select"));
  CHECK_THAT(test::stage_line(ok.output, "semi-bone"), Catch::Contains("pseudo"));
  CHECK_THAT(test::stage_line(ok.output, "moe-semi"), Catch::Contains("semi-joint, semi-bone, semi-motion, select"));
  const auto high = list("high", R"("semi": {"threshold": 1.5})");
  CHECK(high.code != 0);
  CHECK_THAT(high.output, Catch::Contains("semi.threshold must be in [0, 1]"));
  const auto ce = list("ce", R"("methods": ["ce"], "semi": {})");
  CHECK(ce.code != 0);
  CHECK_THAT(ce.output, Catch::Contains("semi") && Catch::Contains("noiseerasar"));
  const auto typo = list("typo", R"("semi": {"treshold": 0.5})");
  CHECK(typo.code != 0);
  CHECK_THAT(typo.output, Catch::Contains("treshold"));
  const auto moe_typo = list("moetypo", R"("semi": {"moe": {"unfreez_experts": false}})");
  CHECK(moe_typo.code != 0);
  CHECK_THAT(moe_typo.output, Catch::Contains("semi.moe") && Catch::Contains("unfreez_experts"));
}
