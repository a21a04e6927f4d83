#pragma once
// The method of a config (ce | coteach | sop | moco) on a dataset, and a Trainer run of it.
#include <memory>

#include "data/dataset.h"
#include "models/factory.h"
#include "train/config.h"
#include "train/engine/method.h"
#include "train/engine/model_spec.h"
#include "train/engine/trainer.h"

namespace ne::train {

std::unique_ptr<Method> make_method(const TrainConfig& cfg, const data::Dataset& ds, torch::Device device);

// Trains cfg's method (make_method) on cfg's modality with the default outputs.
TrainOutcome run_training(const TrainConfig& cfg, const RunOptions& ro);

}  // namespace ne::train
