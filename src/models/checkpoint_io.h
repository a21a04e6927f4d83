#pragma once
// A classifier checkpoint: the state dict (PyTorch names) plus the ModelSpec JSON and a
// format_version, in one LibTorch archive written atomically (temp name + rename).
#include <torch/torch.h>

#include <filesystem>
#include <utility>

#include "models/classifier.h"
#include "models/factory.h"

namespace ne::models {

constexpr int kCheckpointFormatVersion = 1;

void save_classifier(const std::filesystem::path& path, const ModelSpec& spec, ClassifierImpl& model);
// Throws CheckpointError naming the file and the key / shape / version that is wrong.
std::pair<ModelSpec, Classifier> load_classifier(const std::filesystem::path& path, torch::Device device);

}  // namespace ne::models
