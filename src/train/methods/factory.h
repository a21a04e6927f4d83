#pragma once
// The method of a config (ce | coteach | sop) on a dataset.
#include <memory>

#include "data/dataset.h"
#include "models/factory.h"
#include "train/config.h"
#include "train/methods/method.h"

namespace ne::train {

models::ModelSpec model_spec(const TrainConfig& cfg, const data::DatasetMeta& meta, int in_channels = 3);
std::unique_ptr<Method> make_method(const TrainConfig& cfg, const data::Dataset& ds, torch::Device device);

}  // namespace ne::train
