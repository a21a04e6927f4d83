#include "train/pretrain/recipe.h"

namespace ne::train {

TrainConfig pretrain_defaults() {
  TrainConfig c;
  c.name = "pretrain";
  c.method.name = MethodKind::moco;
  c.epochs = 50;
  c.batch_size = 64;
  c.val_fraction = 0;
  c.optim.name = OptimizerKind::sgd;
  c.optim.lr = 0.1;
  c.optim.momentum = 0.9;
  c.optim.nesterov = false;
  c.optim.weight_decay = 1e-4;
  c.schedule.kind = ScheduleKind::cosine;
  c.schedule.warmup_epochs = 2;
  c.schedule.min_factor = 1e-3;
  c.data.window = 50;
  c.data.repeat = 1;
  c.pretrain = PretrainConfig{};
  return c;
}

}  // namespace ne::train
