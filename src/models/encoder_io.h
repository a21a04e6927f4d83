#pragma once
// Pretrained backbones: encoder.pt (written by `pretrain`) and warm starts (train.init_from).
//
// encoder.pt is a noiseerasar checkpoint (models/checkpoint_io.h, the same archive, metadata and
// format_version) of kind "noiseerasar-encoder": the backbone's state-dict entries without the
// classifier head (CTR-GCN / HD-GCN fc.*, ST-GCN fcn.*), the ModelSpec it was built with and the
// input modality ("joint", "bone", ...), plus free-form "pretrain" metadata. A classifier
// checkpoint serves as a backbone file too (its head dropped; its modality is not recorded).
#include <torch/torch.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "models/classifier.h"
#include "models/factory.h"
#include "models/state_dict.h"

namespace ne::models {

// Whether a state-dict key belongs to the backbone's classifier head.
bool is_head_key(Backbone b, const std::string& key);

void save_encoder(const std::filesystem::path& path, const ModelSpec& spec, const std::string& modality,
                  const ClassifierImpl& model, const nlohmann::json& extra = nlohmann::json::object());

struct BackboneFile {
  std::filesystem::path path;
  std::string kind;      // "noiseerasar-encoder" | "noiseerasar-classifier"
  ModelSpec spec;
  std::string modality;  // empty: not recorded (a classifier checkpoint)
  nlohmann::json meta;
  StateDict entries;     // the backbone's entries, no head
};

// Reads an encoder or a classifier checkpoint; CheckpointError naming the file and what is wrong.
BackboneFile read_backbone_file(const std::filesystem::path& path);
// ConfigError when the file's backbone, width, input channels, joints, persons, HD-GCN centre or
// modality differ from the wanted ones, naming every differing key with both values ("file X vs
// config Y"). `modality` empty or the file's unrecorded: not compared.
void check_backbone_compatible(const BackboneFile& f, const ModelSpec& want, const std::string& modality,
                               const std::string& what);
// Copies every backbone entry of f into m (the head keeps its values); CheckpointError on a
// missing key or a shape mismatch.
void load_backbone(ClassifierImpl& m, const BackboneFile& f);
// A network of f's spec with f's backbone (its head unused), on `device`, in eval mode.
Classifier backbone_from_file(const BackboneFile& f, torch::Device device);

}  // namespace ne::models
