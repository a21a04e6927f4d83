#include "models/factory.h"

#include <torch/torch.h>

#include <unordered_set>

#include "common/error.h"
#include "common/json_util.h"
#include "models/ctrgcn.h"
#include "models/hdgcn.h"
#include "models/macs.h"
#include "models/stgcn.h"

namespace ne::models {

void ModelSpec::validate() const {
  NE_CHECK(in_channels >= 1, ConfigError, "model: in_channels must be >= 1, got {}", in_channels);
  NE_CHECK(num_classes >= 1, ConfigError, "model: num_classes must be >= 1, got {}", num_classes);
  NE_CHECK(persons >= 1, ConfigError, "model: persons must be >= 1, got {}", persons);
  NE_CHECK(base_channels >= 8 && base_channels % 8 == 0, ConfigError,
           "model: base_channels must be a positive multiple of 8 (>= 8), got {}", base_channels);
  NE_CHECK(dropout >= 0 && dropout < 1, ConfigError, "model: dropout must be in [0, 1), got {}", dropout);
  layout.validate("model layout");
}

nlohmann::json ModelSpec::to_json() const {
  return {{"backbone", backbone},       {"in_channels", in_channels}, {"num_classes", num_classes},
          {"persons", persons},         {"base_channels", base_channels}, {"dropout", dropout},
          {"layout", layout.to_json()}, {"hdgcn_com", hdgcn_com}};
}

ModelSpec ModelSpec::from_json(const nlohmann::json& j) {
  const std::string what = "model spec";
  NE_CHECK(j.is_object(), ConfigError, "{}: expected a JSON object", what);
  json::check_keys(j, {"backbone", "in_channels", "num_classes", "persons", "base_channels", "dropout", "layout", "hdgcn_com"},
                   what);
  ModelSpec s;
  try {
    if (j.contains("backbone")) s.backbone = parse_backbone(json::get<std::string>(j, "backbone", what));
    s.in_channels = json::get_or<int>(j, "in_channels", s.in_channels, what);
    s.num_classes = json::get_or<int>(j, "num_classes", s.num_classes, what);
    s.persons = json::get_or<int>(j, "persons", s.persons, what);
    s.base_channels = json::get_or<int>(j, "base_channels", s.base_channels, what);
    s.dropout = json::get_or<double>(j, "dropout", s.dropout, what);
    s.hdgcn_com = json::get_or<int>(j, "hdgcn_com", s.hdgcn_com, what);
    if (j.contains("layout")) {
      if (j["layout"].is_string())
        s.layout = layout_by_name(j["layout"].get<std::string>());
      else
        s.layout = SkeletonLayout::from_json(j["layout"], what + " layout");
    }
  } catch (const DataError& e) {
    throw ConfigError(e.what());
  }
  s.validate();
  return s;
}

Classifier make_classifier(const ModelSpec& s) {
  s.validate();
  TrunkOptions o;
  o.in_channels = s.in_channels;
  o.num_classes = s.num_classes;
  o.num_joints = s.layout.num_joints;
  o.persons = s.persons;
  o.base_channels = s.base_channels;
  o.dropout = s.dropout;
  if (s.backbone == Backbone::ctrgcn) return std::make_shared<CtrGcnImpl>(o, s.layout);
  if (s.backbone == Backbone::hdgcn) {
    o.separate_tcn_bias = true;
    return std::make_shared<HdGcnImpl>(o, s.layout, s.hdgcn_com);
  }
  StGcnOptions so;
  so.in_channels = s.in_channels;
  so.num_classes = s.num_classes;
  so.persons = s.persons;
  so.base_channels = s.base_channels;
  so.dropout = s.dropout;
  return std::make_shared<StGcnImpl>(so, s.layout);
}

int64_t count_parameters(const torch::nn::Module& m) {
  std::unordered_set<const void*> seen;
  int64_t n = 0;
  for (const auto& p : m.parameters())
    if (seen.insert(p.unsafeGetTensorImpl()).second) n += p.numel();
  return n;
}

int64_t macs_per_sample(ClassifierImpl& m, const ModelSpec& spec, int64_t frames) {
  const bool was_training = m.is_training();
  m.eval();
  MacCount count;
  {
    torch::InferenceMode guard;
    m.forward(torch::zeros({1, spec.in_channels, frames, spec.layout.num_joints, spec.persons}));
  }
  m.train(was_training);
  return count.total;
}

}  // namespace ne::models
