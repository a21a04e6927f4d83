#include <torch/torch.h>

#include "train/pipeline/moe_finetuner.h"

#include "common/config_fields.h"
#include "common/json_util.h"
#include "common/log.h"
#include "dist/world.h"
#include "train/pipeline/stage_runner.h"

namespace ne::train {

TrainConfig moe_defaults(TrainConfig c) {
  c.method.name = MethodKind::ce;  // the Trainer's method is the MoE; the name is informative only
  c.optim.name = OptimizerKind::sgd;
  c.optim.lr = 0.01;
  c.optim.momentum = 0.9;
  c.optim.nesterov = true;
  c.optim.weight_decay = 5e-4;
  c.schedule.kind = ScheduleKind::step;
  c.schedule.warmup_epochs = 1;
  c.schedule.steps = {10, 20};
  c.epochs = 10;
  c.batch_size = 32;
  return c;
}

nlohmann::json moe_identity(const TrainConfig& cfg, const MoeConfig& mc) {
  return {{"train", cfg.to_json()}, {"moe", config::section_to_json(mc)}};
}

nlohmann::json complete_moe_identity(const nlohmann::json& stored) {
  MoeConfig m;
  config::merge_section(m, stored.at("moe"), "stored MoE options");
  return {{"train", complete_train_config(stored.at("train"))}, {"moe", config::section_to_json(m)}};
}

TrainOutcome MoeFineTuner::run(const RunOptions& ro) {
  const auto& cfg = cfg_;
  const auto& mc = mc_;
  const auto& clean = clean_;
  const std::vector<data::Modality> mods = {data::Modality::joint, data::Modality::bone, data::Modality::motion};
  auto factory = [&](const TrainConfig& c, const data::Dataset& ds, torch::Device d) -> std::unique_ptr<Method> {
    // the Trainer has made the run directory and written config.json; the MoE options beside it
    if (dist::is_writer()) json::write_file(std::filesystem::path(c.out) / c.name / "moe_config.json", moe_identity(c, mc));
    auto m = std::make_unique<MoeMethod>(mc, c, ds.meta().layout, ds.meta().persons, d);
    if (mc.cache_experts) {
      auto lo = loader_options(c, false, mods);
      lo.subset = clean;
      data::Loader l(ds.split("train"), ds.meta().layout, lo,
                     c.labels.empty() ? ds.split("train").labels() : ds.noisy_labels(c.labels, "train"));
      m->build_cache(l);
    }
    return m;
  };
  TrainSetup setup;
  setup.factory = factory;
  setup.modalities = mods;
  setup.subset = clean;
  auto out = Trainer(cfg, ro, setup).run();
  if (out.interrupted) return out;
  // gate weights on the test set: mean per modality and per class
  data::Dataset ds(cfg.dataset);
  auto moe = load_moe(out.run_dir / "expert.pt", parse_device(cfg.device));
  data::Loader test(ds.split("test"), ds.meta().layout, loader_options(cfg, false, mods));
  const int K = ds.meta().num_classes;
  auto sum = torch::zeros({K, 3}, torch::kDouble);
  auto cnt = torch::zeros({K}, torch::kDouble);
  {
    torch::NoGradGuard ng;
    test.start_epoch(0);
    const auto dev = parse_device(cfg.device);
    while (auto b = test.next()) {
      auto w = moe->forward(b->x[0].to(dev), b->x[1].to(dev), b->x[2].to(dev)).weights.to(torch::kCPU).to(torch::kDouble);
      sum.index_add_(0, b->y_true, w);
      cnt.index_add_(0, b->y_true, torch::ones({b->y_true.size(0)}, torch::kDouble));
    }
  }
  auto total = sum.sum(0) / cnt.sum();
  nlohmann::json per_class = nlohmann::json::array();
  for (int c = 0; c < K; ++c) {
    auto row = sum[c] / std::max(1.0, cnt[c].item<double>());
    per_class.push_back({{"class", c}, {"joint", row[0].item<double>()}, {"bone", row[1].item<double>()},
                         {"motion", row[2].item<double>()}});
  }
  out.result["gate_weights_test"] = {{"joint", total[0].item<double>()}, {"bone", total[1].item<double>()},
                                     {"motion", total[2].item<double>()}, {"per_class", per_class}};
  out.result["method"] = "noiseerasar-moe";
  out.result["clean_set_size"] = clean.size();
  out.result["experts_frozen"] = !mc.unfreeze_experts;
  out.result["fuse"] = mc.fuse;
  json::write_file(out.run_dir / "result.json", out.result);
  NE_LOG_INFO("[moe] mean gate weights on test: joint {:.3f} bone {:.3f} motion {:.3f}", total[0].item<double>(),
              total[1].item<double>(), total[2].item<double>());
  return out;
}

}  // namespace ne::train
