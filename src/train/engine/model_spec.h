#pragma once
// The backbone a training config asks for on a dataset (backbone, widths, classes, persons, layout).
#include "data/dataset.h"
#include "models/factory.h"
#include "train/config.h"

namespace ne::train {

models::ModelSpec model_spec(const TrainConfig& cfg, const data::DatasetMeta& meta, int in_channels = 3);

}  // namespace ne::train
