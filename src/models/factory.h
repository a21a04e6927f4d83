#pragma once
// Backbone by name + dataset meta -> module. Used by every later stage.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/skeleton_layout.h"
#include "models/classifier.h"
#include "models/kinds.h"

namespace ne::models {

struct ModelSpec {
  Backbone backbone = Backbone::ctrgcn;
  int in_channels = 3;
  int num_classes = 60;
  int persons = 2;
  int base_channels = 64;  // scales all widths: 64 -> 64/128/256, 16 -> 16/32/64
  double dropout = 0.0;    // before fc (ST-GCN: inside its blocks, reference 0.5)
  ne::SkeletonLayout layout = ne::ntu25_layout();
  int hdgcn_com = 0;  // HD-GCN centre of mass, 1-based (ntu25: 1, 2 or 21); 0 = 21 on ntu25, else the centre

  void validate() const;  // throws ConfigError naming the field
  nlohmann::json to_json() const;
  // Strict: unknown keys and wrong types are ConfigErrors.
  static ModelSpec from_json(const nlohmann::json& j);
};

Classifier make_classifier(const ModelSpec& spec);
// Number of trainable parameters (shared tensors counted once).
int64_t count_parameters(const torch::nn::Module& m);
// Multiply-accumulates of one sample's forward pass (N=1, T frames, spec.persons persons), counted
// analytically from the layer shapes in the reference evaluation form (convs, linear, graph products).
int64_t macs_per_sample(ClassifierImpl& m, const ModelSpec& spec, int64_t frames);

}  // namespace ne::models
