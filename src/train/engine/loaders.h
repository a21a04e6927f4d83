#pragma once
// From a training config to the data the Trainer and the stages read: loader options (training:
// shuffled, augmented, drop_last; evaluation: in order, the test-time crop), the labels a run
// trains on, and the noise ratio a label file records.
#include <cstdint>
#include <string>
#include <vector>

#include "data/dataset.h"
#include "data/loader.h"
#include "train/config.h"

namespace ne::train {

data::LoaderOptions loader_options(const TrainConfig& cfg, bool train, std::vector<data::Modality> modalities);
// The training split's labels a run learns from: labels/<labels>.npy, or the true labels when empty.
std::vector<std::int64_t> training_labels(const data::Dataset& ds, const std::string& labels);
// The noise ratio recorded in labels/<name>.json (0 when clean).
double label_noise_ratio(const data::Dataset& ds, const std::string& labels);
// `idx` repeated `times` times (the NW-UCLA recipe's repeat).
std::vector<std::int64_t> repeated(const std::vector<std::int64_t>& idx, int times);

}  // namespace ne::train
