#include <torch/torch.h>

#include "train/methods/factory.h"

#include "common/error.h"
#include "common/log.h"
#include "train/methods/ce.h"
#include "train/methods/coteach.h"
#include "train/methods/moco.h"
#include "train/methods/sop.h"
#include "train/engine/trainer.h"

namespace ne::train {

std::unique_ptr<Method> make_method(const TrainConfig& cfg, const data::Dataset& ds, torch::Device device) {
  auto spec = model_spec(cfg, ds.meta(), ds.meta().channels);
  switch (cfg.method.name) {
    case MethodKind::ce:
      return std::make_unique<CeMethod>(spec, cfg, device);
    case MethodKind::coteach: {  // its forget rate tau: the Trainer's plan (engine/epoch_plan.h)
      if (!cfg.method.small_loss_knn.empty() && !cfg.method.forget_rate.is_auto())
        NE_LOG_INFO("[coteach] small-loss rank + {} x the kNN label term of {}", cfg.method.knn_weight,
                    cfg.method.small_loss_knn);
      return std::make_unique<CoTeachMethod>(spec, cfg, device, ds.split("train").size());
    }
    case MethodKind::sop: {
      SopOptions o;
      o.num_samples = ds.split("train").size();
      o.lr_u = cfg.method.lr_u;
      o.lr_v = cfg.method.lr_v;
      o.balance = cfg.method.sop_balance;
      o.consistency = cfg.method.sop_consistency;
      o.warmup_epochs = cfg.method.warmup_epochs;
      return std::make_unique<SopMethod>(spec, cfg, o, device);
    }
    case MethodKind::moco: {
      const auto queue = cfg.pretrain.value_or(PretrainConfig{}).queue;
      const auto n = ds.split("train").size();
      NE_CHECK(queue < n, ConfigError,
               "pretrain.queue {} must be smaller than the training set ({} sequences): a larger queue holds several "
               "keys of the same sequence as negatives; use about half of it, or 0 for in-batch negatives", queue, n);
      return std::make_unique<MocoMethod>(spec, cfg, device);
    }
  }
  throw ConfigError("unknown method");
}

TrainOutcome run_training(const TrainConfig& cfg, const RunOptions& ro) {
  TrainSetup setup;
  setup.factory = make_method;
  return Trainer(cfg, ro, std::move(setup)).run();
}

}  // namespace ne::train
