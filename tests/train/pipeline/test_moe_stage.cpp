// The CM-MoE stage (moe_finetuner.h): the Trainer with the MoE method, and the stage's own
// outputs as its observers (moe_report.h): moe_config.json when it starts, the gate weights on the
// test split in result.json when it finishes. Also a gate over a subset of the streams.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <fstream>

#include "common/json_util.h"
#include "data/dataset.h"
#include "models/checkpoint_io.h"
#include "models/factory.h"
#include "test_util.h"
#include "train/engine/loaders.h"
#include "train/pipeline/moe_finetuner.h"

using namespace ne;
using namespace ne::train;
using data::Modality;

namespace {
// The mean gate weight per expert over the test split, and per true class: one sample at a time.
struct Direct {
  std::vector<double> mean;
  std::vector<std::vector<double>> per_class;
};
Direct direct_gate_weights(const std::filesystem::path& ckpt, const data::Dataset& d, const TrainConfig& cfg,
                           const std::vector<Modality>& mods) {
  auto moe = load_moe(ckpt, torch::kCPU);
  const int K = d.meta().num_classes;
  const auto E = mods.size();
  data::Loader test(d.split("test"), d.meta().layout, loader_options(cfg, false, mods));
  test.start_epoch(0);
  std::vector<std::vector<double>> sum(K, std::vector<double>(E, 0.0));
  std::vector<double> count(K, 0.0), total(E, 0.0);
  double n = 0;
  torch::NoGradGuard ng;
  while (auto b = test.next()) {
    const auto w = moe->forward(b->x).weights.to(torch::kDouble);
    for (std::int64_t i = 0; i < w.size(0); ++i) {
      const auto c = b->y_true[i].item<std::int64_t>();
      for (std::size_t k = 0; k < E; ++k) {
        sum[c][k] += w[i][k].item<double>();
        total[k] += w[i][k].item<double>();
      }
      count[c] += 1, n += 1;
    }
  }
  Direct out;
  for (std::size_t k = 0; k < E; ++k) out.mean.push_back(total[k] / n);
  for (int c = 0; c < K; ++c) {
    out.per_class.emplace_back();
    for (std::size_t k = 0; k < E; ++k) out.per_class.back().push_back(sum[c][k] / std::max(1.0, count[c]));
  }
  return out;
}
}  // namespace

TEST_CASE("moe stage: result.json's gate weights are a direct evaluation of expert.pt on the test split, "
          "moe_config.json its identity, any streams",
          "[smoke][moe]") {
  const auto path = test::synth_dataset("--classes 4 --subjects 4 --views 2 --reps 6 --frames 32 --min-length 24 "
                                        "--max-length 32 --persons 1 --distractor-prob 0");
  const data::Dataset d(path);
  const auto streams = GENERATE(std::vector<Modality>{Modality::joint, Modality::bone, Modality::motion},
                                std::vector<Modality>{Modality::joint, Modality::motion});
  test::TempDir dir("ne-moe-stage");
  models::ModelSpec spec;
  spec.base_channels = 8;
  spec.num_classes = d.meta().num_classes;
  spec.persons = d.meta().persons;
  spec.in_channels = d.meta().channels;
  spec.layout = d.meta().layout;
  MoeConfig mc;
  mc.gate_base_channels = 8;
  int seed = 30;
  for (const auto m : streams) {
    torch::manual_seed(seed++);
    const auto p = dir / (std::string(data::modality_name(m)) + ".pt");
    models::save_classifier(p, spec, *models::make_classifier(spec));
    mc.experts.set(m, p);
  }
  auto cfg = moe_defaults(TrainConfig{});
  cfg.dataset = path;
  cfg.out = dir.path.string();
  cfg.name = "moe";
  cfg.epochs = 1;
  cfg.batch_size = 8;
  cfg.data.window = 16;
  RunOptions ro;
  const auto out = MoeFineTuner(cfg, mc, {}).run(ro);
  REQUIRE_FALSE(out.interrupted);
  const auto result = json::read_file(out.run_dir / "result.json");
  CHECK(result == out.result);
  CHECK(json::read_file(out.run_dir / "moe_config.json") == moe_identity(cfg, mc));
  CHECK(result["method"] == "noiseerasar-moe");
  CHECK(result["clean_set_size"] == 0);
  CHECK(result["experts_frozen"] == true);
  CHECK(result["fuse"] == "logits");
  // the gate's outputs are the experts' modalities, in their order
  auto moe = load_moe(out.run_dir / "expert.pt", torch::kCPU);
  std::vector<std::string> names;
  for (const auto m : streams) names.emplace_back(data::modality_name(m));
  CHECK(moe->names == names);
  CHECK(moe->gate->opt.in_channels == static_cast<std::int64_t>(3 * streams.size()));
  const auto want = direct_gate_weights(out.run_dir / "expert.pt", d, cfg, streams);
  const auto& g = result["gate_weights_test"];
  CHECK(g.size() == names.size() + 1);  // a mean per modality and per_class
  double s = 0;
  for (std::size_t k = 0; k < names.size(); ++k) {
    INFO(names[k]);
    CHECK(g[names[k]].get<double>() == Approx(want.mean[k]).epsilon(1e-9));
    s += g[names[k]].get<double>();
  }
  CHECK(s == Approx(1.0));
  REQUIRE(g["per_class"].size() == want.per_class.size());
  for (std::size_t c = 0; c < want.per_class.size(); ++c) {
    CHECK(g["per_class"][c]["class"] == c);
    for (std::size_t k = 0; k < names.size(); ++k)
      CHECK(g["per_class"][c][names[k]].get<double>() == Approx(want.per_class[c][k]).epsilon(1e-9));
  }
  // the epoch line's gate weights and the copies of the experts beside the checkpoint: per modality
  std::ifstream metrics(out.run_dir / "metrics.jsonl");
  std::string line;
  std::getline(metrics, line);
  CHECK(nlohmann::json::parse(line)["mean_gate_weight"].size() == names.size());
  for (const auto& n : names) CHECK(std::filesystem::exists(out.run_dir / ("expert_" + n + ".pt")));
}
