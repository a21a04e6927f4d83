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
// Any LibTorch archive written atomically: serialised in memory first, then written under a unique
// temporary name, fsynced and renamed (fs::write_text_atomic). LibTorch's own file writer turns a
// failed write (a full disk) into std::terminate from its destructor; this way it is an Error
// naming `path`, the previous file intact.
void save_archive_atomic(torch::serialize::OutputArchive& ar, const std::filesystem::path& path);
// Throws CheckpointError naming the file and the key / shape / version that is wrong.
std::pair<ModelSpec, Classifier> load_classifier(const std::filesystem::path& path, torch::Device device);
// Opens a noiseerasar archive (a classifier checkpoint or an encoder, models/encoder_io.h) and
// returns its metadata (format_version checked); `ar` is then ready to read tensors from.
nlohmann::json open_checkpoint(const std::filesystem::path& path, torch::serialize::InputArchive& ar);
// The metadata's model spec; CheckpointError naming `what` when it is malformed.
ModelSpec spec_of_checkpoint(const nlohmann::json& meta, const std::string& what);

}  // namespace ne::models
