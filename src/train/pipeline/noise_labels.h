#pragma once
// Glue between the noise module and a dataset folder: writes labels/<name>.npy + <name>.json
// (atomically) and names label files made on the fly (`train --noise 0.8`).
#include <string>

#include <nlohmann/json.hpp>

#include "data/dataset.h"
#include "noise/noise.h"

namespace ne::train {

// Injects noise into the training split's true labels and writes the label file; returns the report.
nlohmann::json write_noisy_labels(const data::Dataset& ds, const noise::NoiseOptions& o, const std::string& name,
                                  const std::string& split = "train");
// The conventional name of a generated label file, e.g. "symmetric-0.80-seed1".
std::string noise_label_name(const noise::NoiseOptions& o);
// Writes the label file unless an identical one (same name, type, ratio, seed) exists; returns its name.
std::string ensure_noisy_labels(const data::Dataset& ds, const noise::NoiseOptions& o);

}  // namespace ne::train
