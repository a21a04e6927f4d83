// A run over a subset of the streams (`"modalities": ["joint", "motion"]`): one co-teaching stage
// per listed modality, the ensemble and the selection over them, a gate with one weight per
// expert, the summary naming them.
#include <catch2/catch.hpp>

#include <fstream>
#include <set>

#include "common/fs.h"
#include "common/json_util.h"
#include "test_util.h"

using namespace ne;

TEST_CASE("run with modalities [joint, motion]: two experts, their ensemble, selection and gate", "[e2e][pipeline]") {
  const auto ds = test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 6 --frames 32 --min-length 24 "
                                      "--max-length 32 --persons 1 --distractor-prob 0");
  test::TempDir dir("ne-streams");
  const auto cfg = dir / "two.json";
  std::ofstream(cfg) << R"({"name": "two", "dataset": ")" << ds << R"(", "methods": ["noiseerasar"],
      "modalities": ["joint", "motion"], "noise": {"type": "symmetric", "ratio": 0.3, "seed": 2},
      "train": {"epochs": 2, "batch_size": 16, "model": {"base_channels": 8}, "data": {"window": 16, "min_crop": 16}},
      "coteach": {"method": {"num_gradual": 1}},
      "moe": {"train": {"epochs": 1, "batch_size": 16}, "cache_experts": true, "gate_base_channels": 8}})";
  const auto r = test::run_cli("run --config " + cfg.string() + " --out " + (dir / "runs").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  const auto root = dir / "runs" / "two";
  CHECK(std::filesystem::exists(root / "coteach-joint" / "expert.pt"));
  CHECK(std::filesystem::exists(root / "coteach-motion" / "expert.pt"));
  CHECK_FALSE(std::filesystem::exists(root / "coteach-bone"));
  const auto s = json::read_file(root / "summary.json");
  std::set<std::string> modality_of;
  for (const auto& row : s["rows"])
    if (row["method"] == "ensemble" || row["method"] == "noiseerasar") modality_of.insert(row["modality"].get<std::string>());
  CHECK(modality_of == std::set<std::string>{"joint+motion"});
  for (const auto& row : s["rows"])
    if (row["method"] == "ensemble") CHECK(row["weights"] == nlohmann::json{0.6, 0.4});
  REQUIRE(s.contains("gate_weights_test"));
  const auto& g = s["gate_weights_test"];
  CHECK(g.size() == 2);
  CHECK(g["joint"].get<double>() + g["motion"].get<double>() == Approx(1.0));
  const auto sel = json::read_file(root / "select" / "select_report.json");
  CHECK(sel["per_modality"].size() == 2);
  CHECK(sel["per_modality"].contains("motion"));
  CHECK(json::read_file(root / "moe" / "result.json")["gate_weights_test"]["per_class"].size() == 4);
  const auto md = fs::read_text(root / "summary.md");
  const auto at = md.find("Mean CM-MoE gate weights on test:");
  REQUIRE(at != std::string::npos);
  CHECK_THAT(md.substr(at, md.find('\n', at) - at),
             Catch::Matches(R"(Mean CM-MoE gate weights on test: joint [0-9.]+, motion [0-9.]+\.)"));
}
