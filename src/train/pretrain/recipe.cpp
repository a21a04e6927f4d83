#include "train/pretrain/recipe.h"

namespace ne::train {

TrainConfig pretrain_defaults() {
  TrainConfig c;
  c.merge_json(nlohmann::json::parse(R"({
    "name": "pretrain", "method": {"name": "moco"}, "epochs": 50, "batch_size": 64, "val_fraction": 0,
    "optim": {"name": "sgd", "lr": 0.1, "momentum": 0.9, "nesterov": false, "weight_decay": 1e-4},
    "schedule": {"kind": "cosine", "warmup_epochs": 2, "min_factor": 1e-3},
    "data": {"window": 50, "repeat": 1},
    "pretrain": {}
  })"), "the pretrain defaults");
  return c;
}

}  // namespace ne::train
