#pragma once
// Glue between the noise module and a dataset folder: writes labels/<name>.npy + <name>.json
// (atomically) and names label files made on the fly (`train --noise 0.8`).
#include <string>
#include <vector>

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
// Asymmetric partners from a JSON file: a list of K class indices, or an object of the classes to
// change ({"3": 7}; the others keep the cyclic next class). Errors name the file and the entry.
std::vector<int> read_partner_map(const std::string& path, int K);
// Asymmetric partners from a classifier's scores on `split` (N x K .npy): each class's most
// confused other class.
std::vector<int> partners_from_scores(const std::string& path, const data::Dataset& ds, const std::string& split);

}  // namespace ne::train
