// `run` with pretrain.relabel: the knn node relabels the training split by leave-one-out label
// propagation in the encoders' embeddings (the k x alpha setting with the largest leave-one-out
// agreement), writes the labels as a label file beside the run's, and ce-pretrain-relabel-joint
// trains ce from the joint encoder on them (a verdict candidate: the hold-out is the run's); a second run neither
// rewrites the file nor retrains the stage; bad settings are refused naming the key.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "common/json_util.h"
#include "common/npy.h"
#include "test_util.h"

using namespace ne;

TEST_CASE("run with pretrain.relabel: corrected labels as a label file, the ce+pretrain+relabel row, reused on rerun",
          "[e2e][pretrain]") {
  test::TempDir d("ne-relabel");
  const auto ds = test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 8 --frames 32 --min-length 24 "
                                      "--max-length 32 --persons 1 --jitter 0.004 --distractor-prob 0");
  const auto cfg = d / "rl.json";
  std::ofstream(cfg) << R"({"name": "rl", "dataset": ")" << ds << R"(", "out": ")" << (d / "runs").string() << R"(",
      "noise": {"type": "symmetric", "ratio": 0.5, "seed": 1},
      "methods": ["ce"],
      "train": {"epochs": 1, "batch_size": 16, "model": {"base_channels": 8}, "data": {"window": 16, "min_crop": 16},
                "schedule": {"kind": "step", "warmup_epochs": 0, "steps": [1]}},
      "pretrain": {"out": ")" << (d / "encoders").string() << R"(", "knn_k": 5, "relabel": true,
                   "relabel_k": [3, 5], "relabel_alpha": [0.5, 0.9],
                   "train": {"epochs": 1, "batch_size": 16, "pretrain": {"queue": 32, "knn_every": 0}}}})";
  const auto first = test::run_cli("run --threads 1 --seed 1 --config " + cfg.string());
  INFO(first.output);
  REQUIRE(first.code == 0);
  const auto root = d / "runs" / "rl-seed1";
  std::set<std::string> methods;
  const auto summary = json::read_file(root / "summary.json");
  for (const auto& r : summary["rows"]) methods.insert(r["method"].get<std::string>());
  CHECK(methods == std::set<std::string>{"ce", "ce+pretrain", "ce+pretrain+relabel"});
  const auto rep = json::read_file(root / "knn/report.json")["relabel"];
  REQUIRE(rep["tried"].size() == 4);
  double best = -1;
  for (const auto& t : rep["tried"]) best = std::max(best, t["agreement"].get<double>());
  const auto name = rep["name"].get<std::string>();
  CHECK_THAT(name, Catch::StartsWith("symmetric-0.50-seed1-lp-"));
  const auto file = std::filesystem::path(ds) / "labels" / (name + ".npy");
  const auto fixed = npy::load<std::int64_t>(file);
  const auto given = npy::load<std::int64_t>(std::filesystem::path(ds) / "labels" / "symmetric-0.50-seed1.npy");
  REQUIRE(fixed.size() == given.size());
  std::size_t same = 0;
  for (std::size_t i = 0; i < fixed.size(); ++i) {
    REQUIRE((fixed[i] >= 0 && fixed[i] < 4));
    same += fixed[i] == given[i];
  }
  CHECK(double(same) / fixed.size() == Approx(best));  // the chosen setting's agreement
  CHECK(rep["changed"].get<double>() == Approx(1.0 - best));
  const auto c = json::read_file(root / "ce-pretrain-relabel-joint/config.json");
  CHECK(c["labels"] == name);
  // a verdict candidate: its hold-out is the run's (drawn by and scored on the run's labels:
  // TrainSetup::split_labels, tests/train/pipeline/test_semi.cpp)
  REQUIRE(summary.contains("verdict"));
  CHECK(summary["verdict"]["val_acc"].contains("ce+pretrain+relabel"));
  CHECK(summary["verdict"]["val_acc"].contains("ce"));
  CHECK(c["description"] == "ce+pretrain+relabel: trained on the corrected labels, validated on the run's labels");
  CHECK_THAT(c["init_from"].get<std::string>(), Catch::Contains("-joint-"));
  // a second run: the labels are the same, so neither the file nor the stage is redone
  const auto mtime = std::filesystem::last_write_time(file);
  const auto again = test::run_cli("run --threads 1 --seed 1 --config " + cfg.string());
  INFO(again.output);
  REQUIRE(again.code == 0);
  CHECK(std::filesystem::last_write_time(file) == mtime);
  CHECK_THAT(again.output, Catch::Contains("stage ce-pretrain-relabel-joint: done already"));
  // the knn node too is reused (its propagation takes minutes on real data), until a setting of it changes
  CHECK_THAT(again.output, Catch::Contains("stage knn: done already"));
  std::string text;
  {
    std::ifstream in(cfg);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const auto at = text.find(R"("knn_k": 5)");
  REQUIRE(at != std::string::npos);
  text.replace(at, 10, R"("knn_k": 4)");
  std::ofstream(cfg) << text;
  const auto third = test::run_cli("run --threads 1 --seed 1 --config " + cfg.string());
  INFO(third.output);
  REQUIRE(third.code == 0);
  CHECK_THAT(third.output, !Catch::Contains("stage knn: done already"));
  CHECK(json::read_file(root / "knn/report.json")["k"] == 4);
}

TEST_CASE("run config: pretrain.relabel settings out of range and an unknown knn_estimator are refused naming the key", "[smoke][pretrain][config]") {
  test::TempDir d("ne-relabel-cfg");
  const auto ds = test::synth_dataset("--classes 4");
  auto list = [&](const std::string& name, const std::string& extra) {
    const auto cfg = d / (name + ".json");
    std::ofstream(cfg) << R"({"name": ")" << name << R"(", "dataset": ")" << ds << R"(", "out": ")" << d.path.string()
                       << R"(", "methods": ["ce"], "noise": {"type": "symmetric", "ratio": 0.5}, "pretrain": {"relabel": true)"
                       << extra << "}}";
    return test::run_cli("run --list-stages --config " + cfg.string());
  };
  const auto ok = list("ok", "");
  INFO(ok.output);
  REQUIRE(ok.code == 0);
  CHECK_THAT(test::stage_line(ok.output, "ce-pretrain-relabel-joint"), Catch::Contains("pretrain-joint, knn"));
  const auto alpha = list("alpha", R"(, "relabel_alpha": [0.9, 1.0])");
  CHECK(alpha.code != 0);
  CHECK_THAT(alpha.output, Catch::Contains("pretrain.relabel_alpha must be in (0, 1)"));
  const auto k = list("k", R"(, "relabel_k": [])");
  CHECK(k.code != 0);
  CHECK_THAT(k.output, Catch::Contains("pretrain.relabel_k"));
  // the kNN estimator: the two names pass, another is refused naming the key and the value
  CHECK(list("ds", R"(, "knn_estimator": "dawid-skene")").code == 0);
  const auto est = list("est", R"(, "knn_estimator": "median")");
  CHECK(est.code != 0);
  CHECK_THAT(est.output, Catch::Contains("pretrain.knn_estimator") && Catch::Contains("median"));
}
