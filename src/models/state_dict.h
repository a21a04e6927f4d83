#pragma once
// PyTorch-compatible state dicts: the names and order `module.state_dict()` gives in Python
// (per module: own parameters, own buffers, then children in registration order), plus the
// alias names some official modules emit. Loading checks names and shapes.
#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

#include "models/classifier.h"

namespace ne::models {

using StateDict = std::vector<std::pair<std::string, torch::Tensor>>;

StateDict module_state_dict(const torch::nn::Module& m, const std::string& prefix = "");
// With the classifier's aliases inserted after the last entry of their canonical prefix.
StateDict classifier_state_dict(const ClassifierImpl& m);
// Copies `entries` into the classifier. Strips a leading "module." (DataParallel) from every name.
// Throws CheckpointError (naming `what`) listing missing keys, unexpected keys and shape
// mismatches when the names or shapes differ; alias entries must equal their canonical ones.
void load_classifier_state(ClassifierImpl& m, StateDict entries, const std::string& what);
// "name [d0, d1, ...]" lines, one per entry.
std::string describe(const StateDict& sd);

}  // namespace ne::models
