#include <torch/torch.h>

#include "train/pipeline/moe_finetuner.h"

#include "common/config_fields.h"
#include "train/pipeline/moe_report.h"
#include "train/pipeline/stage_runner.h"
#include "train/engine/loaders.h"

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

TrainSetup MoeFineTuner::setup(const ProcessContext& proc) const {
  TrainSetup setup;
  setup.modalities = mc_.experts.modalities();
  setup.subset = clean_;
  auto method_mc = mc_;
  if (residual_.forget_rate) method_mc.forget_rate = *residual_.forget_rate;
  if (residual_.noise_correction) method_mc.noise_correction = *residual_.noise_correction;
  setup.factory = [mc = std::move(method_mc), clean = clean_, par = proc.parallel](const TrainConfig& c, const data::Dataset& ds,
                                                                 torch::Device d) -> std::unique_ptr<Method> {
    auto m = std::make_unique<MoeMethod>(mc, c, ds.meta().layout, ds.meta().persons, d);
    m->set_parallel(par);  // the cache's scoring is shared out over a job's processes (the Trainer's own, again)
    if (mc.cache_experts) {
      auto lo = loader_options(c, false, mc.experts.modalities());
      lo.subset = clean;
      data::Loader l(ds.split("train"), ds.meta().layout, lo,
                     training_labels(ds, c.labels));
      m->build_cache(l);
    }
    return m;
  };
  return setup;
}

TrainOutcome MoeFineTuner::run(const RunOptions& ro) {
  auto with = ro;  // the Trainer and the factory's cache work in the same processes
  with.context = ro.process();
  Trainer t(cfg_, with, setup(with.context));
  t.add_observer(std::make_shared<IdentityFileWriter>("moe_config.json", moe_identity(cfg_, mc_)));
  t.add_observer(std::make_shared<GateWeightsReport>(mc_, clean_.size()));
  return t.run();
}

}  // namespace ne::train
