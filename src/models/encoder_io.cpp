#include <torch/torch.h>

#include "models/encoder_io.h"

#include <map>
#include <vector>

#include "common/error.h"
#include "models/checkpoint_io.h"

namespace ne::models {

bool is_head_key(Backbone b, const std::string& key) {
  const std::string head = b == Backbone::stgcn ? "fcn." : "fc.";
  return key.compare(0, head.size(), head) == 0;
}

void save_encoder(const std::filesystem::path& path, const ModelSpec& spec, const std::string& modality,
                  const ClassifierImpl& model, const nlohmann::json& extra) {
  torch::serialize::OutputArchive ar;
  nlohmann::json meta = {{"format_version", kCheckpointFormatVersion}, {"kind", "noiseerasar-encoder"},
                         {"spec", spec.to_json()}, {"modality", modality}, {"pretrain", extra}};
  ar.write("__noiseerasar_meta__", c10::IValue(meta.dump()));
  for (auto& [k, v] : module_state_dict(model))
    if (!is_head_key(spec.backbone, k)) ar.write(k, v.detach().to(torch::kCPU), /*is_buffer=*/!v.requires_grad());
  save_archive_atomic(ar, path);
}

BackboneFile read_backbone_file(const std::filesystem::path& path) {
  const std::string what = path.string();
  torch::serialize::InputArchive ar;
  BackboneFile f;
  f.path = path;
  f.meta = open_checkpoint(path, ar);
  f.kind = f.meta.value("kind", std::string("noiseerasar-classifier"));
  NE_CHECK(f.kind == "noiseerasar-encoder" || f.kind == "noiseerasar-classifier", CheckpointError,
           "{}: a '{}' checkpoint, neither an encoder nor a classifier", what, f.kind);
  f.spec = spec_of_checkpoint(f.meta, what);
  f.modality = f.meta.value("modality", std::string());
  auto model = make_classifier(f.spec);
  for (auto& [k, v] : module_state_dict(*model)) {
    if (is_head_key(f.spec.backbone, k)) continue;
    torch::Tensor t;
    NE_CHECK(ar.try_read(k, t), CheckpointError, "{}: missing key '{}' (expected shape {})", what, k, c10::str(v.sizes()));
    NE_CHECK(t.sizes() == v.sizes(), CheckpointError, "{}: key '{}' has shape {}, its spec says {}", what, k,
             c10::str(t.sizes()), c10::str(v.sizes()));
    f.entries.emplace_back(k, t);
  }
  return f;
}

void check_backbone_compatible(const BackboneFile& f, const ModelSpec& want, const std::string& modality,
                               const std::string& what) {
  std::vector<std::string> diff;
  auto cmp = [&](const char* key, const auto& file, const auto& cfg) {
    if (!(file == cfg)) diff.push_back(fmt::format("{}: file {} vs config {}", key, file, cfg));
  };
  cmp("backbone", backbone_name(f.spec.backbone), backbone_name(want.backbone));
  cmp("base_channels", f.spec.base_channels, want.base_channels);
  cmp("in_channels", f.spec.in_channels, want.in_channels);
  cmp("num_point", f.spec.layout.num_joints, want.layout.num_joints);
  cmp("layout", f.spec.layout.name, want.layout.name);
  cmp("persons", f.spec.persons, want.persons);
  if (want.backbone == Backbone::hdgcn) cmp("hdgcn_com", f.spec.hdgcn_com, want.hdgcn_com);
  if (!f.modality.empty() && !modality.empty()) cmp("modality", f.modality, modality);
  if (diff.empty()) return;
  std::string msg;
  for (const auto& d : diff) msg += (msg.empty() ? "" : "; ") + d;
  throw ConfigError(fmt::format("{} {}: the pretrained backbone does not fit this network ({})", what, f.path.string(), msg));
}

void load_backbone(ClassifierImpl& m, const BackboneFile& f) {
  std::map<std::string, torch::Tensor> in(f.entries.begin(), f.entries.end());
  torch::NoGradGuard ng;
  for (auto& [k, v] : module_state_dict(m)) {
    if (is_head_key(f.spec.backbone, k)) continue;
    auto it = in.find(k);
    NE_CHECK(it != in.end(), CheckpointError, "{}: no entry '{}' for this network", f.path.string(), k);
    NE_CHECK(it->second.sizes() == v.sizes(), CheckpointError, "{}: '{}': file {} vs network {}", f.path.string(), k,
             c10::str(it->second.sizes()), c10::str(v.sizes()));
    v.copy_(it->second.to(v.device()).to(v.scalar_type()));
  }
}

Classifier backbone_from_file(const BackboneFile& f, torch::Device device) {
  auto net = make_classifier(f.spec);
  load_backbone(*net, f);
  net->to(device);
  net->train(false);
  return net;
}

}  // namespace ne::models
